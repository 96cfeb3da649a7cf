"""hapticbed: a MuJoCo testbed for haptic devices and haptic rendering algorithms."""

__version__ = "0.1.0"
