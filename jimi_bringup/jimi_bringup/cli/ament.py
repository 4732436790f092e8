"""Ament index look-ups (pure: no rclpy): packages, their executables and share folders.

The index is the one of the sourced workspace: every prefix of ``AMENT_PREFIX_PATH`` that
holds ``share/ament_index/resource_index/packages/<package>``. Executables are what
``ros2 run`` finds: executable regular files in ``<prefix>/lib/<package>/``.
"""

from __future__ import annotations

import difflib
import os
from pathlib import Path

from jimi_bringup.cli.errors import UnknownExecutableError, UnknownPackageError

_MARKERS = Path('share') / 'ament_index' / 'resource_index' / 'packages'


def prefixes(ament_prefix_path: str | None = None) -> list[Path]:
    """The prefixes of ``AMENT_PREFIX_PATH`` (or the given string), in search order."""
    raw = (
        os.environ.get('AMENT_PREFIX_PATH', '') if ament_prefix_path is None else ament_prefix_path
    )
    return [Path(p) for p in raw.split(os.pathsep) if p]


def packages(ament_prefix_path: str | None = None) -> dict[str, Path]:
    """Map package name -> prefix; the first prefix that has a package wins (overlay order)."""
    found: dict[str, Path] = {}
    for prefix in prefixes(ament_prefix_path):
        marker_dir = prefix / _MARKERS
        if not marker_dir.is_dir():
            continue
        for marker in sorted(marker_dir.iterdir()):
            found.setdefault(marker.name, prefix)
    return found


def close_matches(word: str, choices: list[str], n: int = 3) -> str:
    """`` (did you mean: a, b?)`` for the closest ``choices`` of ``word``, or ``''``."""
    matches = difflib.get_close_matches(word, choices, n=n, cutoff=0.5)
    if not matches:
        lowered = word.lower()
        matches = [c for c in choices if lowered in c.lower()][:n]
    return f' (did you mean: {", ".join(matches)}?)' if matches else ''


def package_prefix(package: str, ament_prefix_path: str | None = None) -> Path:
    """The install prefix of ``package``; UnknownPackageError names close matches."""
    index = packages(ament_prefix_path)
    if package not in index:
        msg = (
            f'package {package!r} not found in the ament index (AMENT_PREFIX_PATH has '
            f'{len(index)} packages; did you source env.sh?)'
            f'{close_matches(package, sorted(index))}'
        )
        raise UnknownPackageError(msg) from None
    return index[package]


def share_dir(package: str, ament_prefix_path: str | None = None) -> Path:
    """``<prefix>/share/<package>``."""
    return package_prefix(package, ament_prefix_path) / 'share' / package


def executables(package: str, ament_prefix_path: str | None = None) -> dict[str, Path]:
    """Map executable name -> path for ``<prefix>/lib/<package>/`` (empty if none)."""
    lib = package_prefix(package, ament_prefix_path) / 'lib' / package
    if not lib.is_dir():
        return {}
    return {
        p.name: p
        for p in sorted(lib.iterdir())
        if p.is_file() and os.access(p, os.X_OK) and not p.name.startswith('.')
    }


def executable_path(package: str, executable: str, ament_prefix_path: str | None = None) -> Path:
    """The path of ``executable`` of ``package``; errors name close matches."""
    exes = executables(package, ament_prefix_path)
    if executable not in exes:
        listing = ', '.join(sorted(exes)) or 'none'
        msg = (
            f'package {package!r} has no executable {executable!r}'
            f'{close_matches(executable, sorted(exes))}; its executables: {listing}'
        )
        raise UnknownExecutableError(msg) from None
    return exes[executable]
