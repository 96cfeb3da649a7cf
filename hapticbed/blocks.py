"""Import every built-in block module so that it registers itself (hapticbed.registry)."""

from hapticbed import actuation, allocation, estimation, operator, passivity  # noqa: F401
from hapticbed.devices import fivebar, onedof  # noqa: F401
from hapticbed.rendering import base, damper, friction, wall  # noqa: F401
