"""Record profiles: named YAML lists of topic patterns (``config/record_profiles/<name>.yaml``).

A profile is found in the installed share folder (``share/jimi_bringup/config/record_profiles``)
or, for a source checkout that was not rebuilt, next to the package sources.
"""

from __future__ import annotations

from dataclasses import dataclass
import fnmatch
from pathlib import Path

import yaml

from jimi_bringup.cli import ament
from jimi_bringup.cli.ament import close_matches
from jimi_bringup.cli.errors import CliError, UnknownPackageError

_SOURCE_DIR = Path(__file__).resolve().parents[2] / 'config' / 'record_profiles'


class ProfileError(CliError):
    """A record profile that does not exist or is malformed."""


@dataclass(frozen=True)
class RecordProfile:
    """A named set of topic glob patterns (names without the leading '/')."""

    name: str
    patterns: tuple[str, ...]
    description: str = ''

    def matches(self, topic: str) -> bool:
        """True if ``topic`` (absolute or relative) matches one of the patterns."""
        name = topic.lstrip('/')
        return any(fnmatch.fnmatchcase(name, p.lstrip('/')) for p in self.patterns)


def profile_dirs() -> list[Path]:
    """Where profiles are looked up, in order."""
    dirs = []
    try:
        dirs.append(ament.share_dir('jimi_bringup') / 'config' / 'record_profiles')
    except UnknownPackageError:
        pass
    dirs.append(_SOURCE_DIR)
    return [d for d in dirs if d.is_dir()]


def available_profiles() -> list[str]:
    """Names of every profile found."""
    return sorted({p.stem for d in profile_dirs() for p in d.glob('*.yaml')})


def parse_profile(name: str, text: str) -> RecordProfile:
    """Parse a profile's YAML text; ProfileError names what is wrong."""
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ProfileError(f'record profile {name!r}: malformed YAML: {exc}') from None
    if not isinstance(data, dict) or not isinstance(data.get('topics'), list):
        raise ProfileError(f'record profile {name!r}: needs a "topics:" list of patterns')
    patterns = data['topics']
    if not patterns or not all(isinstance(p, str) and p.strip() for p in patterns):
        raise ProfileError(f'record profile {name!r}: topics must be non-empty strings')
    return RecordProfile(
        name, tuple(p.strip() for p in patterns), str(data.get('description', ''))
    )


def load_profile(name: str) -> RecordProfile:
    """The profile called ``name`` (or a path to a profile YAML file)."""
    path = Path(name)
    if path.suffix in ('.yaml', '.yml') and path.is_file():
        return parse_profile(path.stem, path.read_text())
    for directory in profile_dirs():
        candidate = directory / f'{name}.yaml'
        if candidate.is_file():
            return parse_profile(name, candidate.read_text())
    names = available_profiles()
    raise ProfileError(
        f'no record profile {name!r}{close_matches(name, names)}; profiles: {", ".join(names)}'
    )
