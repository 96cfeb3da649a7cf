"""Import every built-in block module so that it registers itself (hapticbed.registry)."""

from hapticbed import actuation, estimation, operator, passivity  # noqa: F401
from hapticbed.devices import fivebar, onedof  # noqa: F401
from hapticbed.rendering import base, wall  # noqa: F401
