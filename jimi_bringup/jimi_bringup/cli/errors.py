"""Errors of the `jimi` command-line tool and its library parts (bag recorder, player)."""

from __future__ import annotations


class CliError(Exception):
    """A user-facing error: printed as ``jimi <verb>: error: <message>``, exit code non-zero."""

    exit_code: int = 1


class UnknownPackageError(CliError):
    """The package is not in the ament index (AMENT_PREFIX_PATH)."""


class UnknownExecutableError(CliError):
    """The package has no such executable in ``lib/<package>/``."""


class UnknownTopicError(CliError):
    """The topic did not appear in the graph within the wait time."""


class UnknownTypeError(CliError):
    """A message type name that cannot be resolved or imported."""


class MessageFieldError(CliError):
    """YAML for a message is malformed, names an unknown field or has a value of a wrong type."""


class OutputExistsError(CliError):
    """The bag output folder exists already (bags are never overwritten)."""


class NotABagError(CliError):
    """The path is not a rosbag2 bag, or the bag is truncated / corrupt."""
