"""Errors of jimi_estimator: one module, one hierarchy (STYLE.md, rosbags' errors.py)."""

from __future__ import annotations


class EstimatorError(Exception):
    """Base class of every error raised by jimi_estimator."""


class EstimatorParameterError(EstimatorError, ValueError):
    """A configuration value is refused; the message names the parameter, value and range."""


class MeasurementError(EstimatorError, ValueError):
    """A measurement cannot be used (NaN/inf, stamp going backwards, wrong shape)."""


class BagError(EstimatorError):
    """A bag cannot be read or holds no usable actuator data."""


class IdentificationError(EstimatorError):
    """System identification failed (too little excitation, singular regression)."""


def check_range(name: str, value: float, low: float, high: float) -> float:
    """Return value as float if low <= value <= high (finite), else raise naming all three."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise EstimatorParameterError(f'{name} = {value!r}: expected a number') from None
    if not (low <= number <= high):  # also refuses NaN
        raise EstimatorParameterError(
            f'{name} = {value!r} is out of range: allowed [{low:g}, {high:g}]'
        ) from None
    return number
