"""Errors of the launcher: every one is raised before any process starts, except ProcessError.

Messages name the file, the place in the description (``actions[2].node``), the offending value
and what would have been accepted, so that a user can fix the description without reading code.
"""


class LaunchError(Exception):
    """Base of every launcher error; the CLI turns it into a one-paragraph message, exit 2."""


class DescriptionError(LaunchError):
    """A launch description is malformed: unknown key, wrong type, missing required key."""


class SubstitutionError(LaunchError):
    """A ``$(...)`` substitution is malformed or names an unknown argument or function."""


class ArgumentError(LaunchError):
    """A launch argument is unknown, missing, malformed or outside its allowed choices."""


class ResolutionError(LaunchError):
    """The resolved launch cannot run: missing parameter file, executable, plugin, name clash."""


class ProcessError(LaunchError):
    """A process could not be started or managed (raised while the launch runs)."""
