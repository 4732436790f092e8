"""Errors of jimi_description."""


class DescriptionError(ValueError):
    """A robot description (YAML) is missing a key, has a bad value or a wrong unit range."""
