"""Environment force laws, one per module, registered by name (hapticbed.registry.renderers)."""

from __future__ import annotations

from hapticbed.rendering.base import LoopContext, NoRenderer, Renderer
from hapticbed.rendering.wall import Wall

__all__ = ["LoopContext", "NoRenderer", "Renderer", "Wall"]
