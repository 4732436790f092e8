"""Errors of jimi_sim (one module, STYLE.md 8)."""


class SimError(RuntimeError):
    """Base class of every error the simulator raises."""


class SimConfigError(SimError, ValueError):
    """A simulator setting is out of its allowed range (the message names it, its value, range)."""


class SimStateError(SimError):
    """The simulated state became impossible (non-finite, event storm, bad initial state)."""


class SimInputError(SimError, ValueError):
    """A step input is malformed: wrong actuator names, non-finite values."""
