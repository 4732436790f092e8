"""Errors of jimi_control (one module, as in rosbags: messages are built, then raised)."""


class ControlError(RuntimeError):
    """Base class of every error raised by the controller cores."""


class ControlParameterError(ControlError, ValueError):
    """A control parameter is outside its allowed range (the message names name, value, range)."""


class StateError(ControlError, ValueError):
    """An estimated robot state is impossible (non-finite values, wrong shape)."""


class QPError(ControlError):
    """The stance QP could not be built (for example a non-finite matrix entry)."""


class PlantError(ControlError):
    """The simulated plant of a scenario refused to continue (e.g. a simulator event storm)."""
