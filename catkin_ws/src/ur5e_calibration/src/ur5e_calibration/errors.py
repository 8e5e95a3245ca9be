"""Exceptions of ur5e_calibration."""


class CalibrationError(Exception):
    """A calibration cannot be made or must not be used; the message says why and what to do."""
