"""Passivity layers: wrap the environment renderer to keep the rendered port passive.

A passivity layer is a Renderer that wraps another (`inner`). The identity layer is the
default; time-domain passivity (PO/PC, Hannaford & Ryu 2002) is added as another registered
layer, so any wall or renderer can be wrapped without changing either.
"""

from __future__ import annotations

from typing import Literal

from hapticbed.registry import Block, passivity
from hapticbed.rendering.base import Renderer


@passivity.register
class NoPassivityParams(Block):
    """`[passivity] type = "none"`: render the environment as it is."""

    type: Literal["none"]

    def build(self, inner: Renderer) -> Renderer:
        return inner
