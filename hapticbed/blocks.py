"""Import every built-in block module so that it registers itself (hapticbed.registry)."""

from hapticbed import actuation, estimation, estimation_model, lorentz, operator, passivity  # noqa: F401
from hapticbed.devices import fivebar, maglev, onedof  # noqa: F401
from hapticbed.rendering import base, contact6, friction6, impedance, wall  # noqa: F401
