"""Offline analyses of a device (no simulation): force manipulability, ..."""
