"""Set values of a boards YAML in place, keeping its comments, order and layout.

boards.yaml is documentation as much as data (a comment beside every key), so a measured value
(the joint range of the driver's `~/sweep_limits`) replaces only the value on its key's line
and that line's comment. The result is validated as a boards file before it replaces the old
one (atomically); a file written through a symlink (a symlink install) changes its target.
"""

from __future__ import annotations

from collections.abc import Mapping
import os
from pathlib import Path
import re

import yaml

from jimi_hardware.board_config import boards_from_dict
from jimi_hardware.errors import ConfigError

_KEY = re.compile(r'^(?P<indent>\s*)(?P<key>[A-Za-z_][A-Za-z0-9_]*):(?P<rest>.*)$')


def _indent(line: str) -> int:
    return len(line) - len(line.lstrip(' '))


def _is_content(line: str) -> bool:
    stripped = line.strip()
    return bool(stripped) and not stripped.startswith('#')


def _board_block(lines: list[str], board: str, file: Path) -> tuple[int, int, int]:
    """(first line, end line, key indent) of `board`'s mapping under `boards:`."""
    try:
        top = next(i for i, line in enumerate(lines) if re.match(r'^boards:\s*(#.*)?$', line))
    except StopIteration:
        raise ConfigError(f'boards file {file}: no top-level "boards:" mapping') from None
    for i in range(top + 1, len(lines)):
        line = lines[i]
        if _is_content(line) and _indent(line) == 0:
            break
        match = _KEY.match(line)
        if match and match['key'] == board and not match['rest'].split('#')[0].strip():
            end = i + 1
            while end < len(lines) and not (
                _is_content(lines[end]) and _indent(lines[end]) <= _indent(line)
            ):
                end += 1
            keys = [_indent(x) for x in lines[i + 1 : end] if _is_content(x)]
            if not keys:
                break
            return i, end, min(keys)
    raise ConfigError(f'boards file {file}: no board {board!r} under "boards:"')


def set_board_values(
    path: str | Path, values: Mapping[str, Mapping[str, float]], comment: str = ''
) -> Path:
    """Set `values[board][key]` in the boards YAML at `path`; returns the file written.

    A key missing from a board's entry is added at its end. `comment` replaces the comment of
    every line set ('' keeps none). Refused (ConfigError, the file untouched): no such board,
    or a result that is not a valid boards file (e.g. joint_min >= joint_max).
    """
    file = Path(path).expanduser().resolve()
    try:
        lines = file.read_text().splitlines()
    except OSError as exc:
        raise ConfigError(f'boards file {file}: {exc.strerror}') from None
    suffix = f'  # {comment}' if comment else ''
    for board, entries in values.items():
        start, end, indent = _board_block(lines, board, file)
        for key, value in entries.items():
            text = f'{" " * indent}{key}: {float(value)!r}{suffix}'
            for i in range(start + 1, end):
                match = _KEY.match(lines[i])
                if match and match['key'] == key and len(match['indent']) == indent:
                    lines[i] = text
                    break
            else:
                last = max(i for i in range(start + 1, end) if _is_content(lines[i]))
                lines.insert(last + 1, text)
                end += 1
    new_text = '\n'.join(lines) + '\n'
    try:
        boards_from_dict(yaml.safe_load(new_text), str(file))
    except yaml.YAMLError as exc:
        raise ConfigError(f'boards file {file}: the edit would not be valid YAML: {exc}') from None
    tmp = file.with_name(f'.{file.name}.{os.getpid()}.tmp')
    try:
        tmp.write_text(new_text)
        tmp.replace(file)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise ConfigError(f'boards file {file}: cannot write: {exc.strerror}') from None
    return file
