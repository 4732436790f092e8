"""Errors of jimi_driver: one hierarchy under the hardware contract's (STYLE.md "Errors").

`ConfigError` and `DecodeError` are the hardware contract's (jimi_hardware.errors), re-exported
here because the driver raises them too; `HardwareError` catches every error of both packages.
"""

from __future__ import annotations

from jimi_hardware.errors import ConfigError, DecodeError, HardwareError

__all__ = [
    'CalibrationError',
    'ConfigError',
    'DecodeError',
    'DriverError',
    'HardwareError',
    'SessionError',
    'SourceUnavailableError',
]


class DriverError(HardwareError):
    """Base class of the errors only jimi_driver raises."""


class CalibrationError(DriverError):
    """The calibration routine could not finish (no data, spring never settled, timeout)."""


class SessionError(DriverError):
    """A board did not answer discovery / session start, or refused the session."""


class SourceUnavailableError(DriverError):
    """A selected pose source cannot be used here (e.g. the DataStream SDK is not installed)."""
