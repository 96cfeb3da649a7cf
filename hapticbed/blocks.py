"""Import every built-in block module so that it registers itself (hapticbed.registry)."""

from hapticbed import (  # noqa: F401
    actuation,
    allocation,
    estimation,
    estimation_model,
    lorentz,
    operator,
    passivity,
)
from hapticbed.devices import fivebar, maglev, onedof  # noqa: F401
from hapticbed.rendering import base, contact6, damper, friction, friction6, impedance, wall  # noqa: F401
