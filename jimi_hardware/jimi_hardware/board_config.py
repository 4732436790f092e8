"""Board YAML (`config/boards.yaml`) and calibration YAML: load, validate, write.

One entry per motor board: which actuator it drives (a key of the robot description's
`actuators`, which gives G_er, G_je and the spring of 4.4), how to reach it, encoder directions
and resolution, and its limits. Every value is SI; ranges are checked here and a bad value is
refused with the key, the value and the allowed range.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
import ipaddress
import math
import os
from pathlib import Path
import time
from typing import Any

import yaml

from jimi_hardware.errors import ConfigError

CONFIG_DIR = Path(__file__).resolve().parent.parent / 'config'
# [V] the motor boards' supply rating: their drivers take no more than 48 V (thesis 4.7)
BOARD_RATED_VOLTAGE = 48.0
"""The source tree's config folder (the installed share/ copy is found by `default_path`)."""


@dataclass(frozen=True)
class BoardConfig:
    """One motor board's entry of boards.yaml (units beside each field)."""

    name: str  # actuator name, e.g. 'hip', 'knee' (topic actuators/<name>/...)
    board_id: int  # board id [0, 65534], must match its ANNOUNCE
    address: str  # board IPv4; '' = learn it from discovery
    port: int  # board UDP port
    actuator: str  # key in the robot description's `actuators` (gearing, spring)
    rotor_direction: int  # +1 / -1: sign from rotor encoder counts to theta_r
    hypo_direction: int  # +1 / -1: sign from hypocycloid counts to theta_e
    counts_per_rev: int  # expected encoder resolution [counts/rev]; checked against ANNOUNCE
    status_rate_hz: int  # [Hz]
    board_command_timeout_ms: int  # board-side watchdog [ms]
    session_timeout_ms: int  # board closes the session after this host silence [ms]
    max_current: float  # |i_m| limit [A]
    max_duty: float  # |duty| limit [0, 1]
    max_voltage: float  # |v_m| limit [V]
    joint_min: float  # soft joint range, lower end [rad]
    joint_max: float  # soft joint range, upper end [rad]
    wiring_limit: float  # |theta_j| beyond which the cable is at risk [rad]; inf = no guard
    reference_angle: float  # joint angle at the calibration hard stop [rad]
    reference_direction: int  # +1 / -1: direction the calibration drives towards the stop


_RANGES: dict[str, tuple[float, float]] = {
    'board_id': (0, 0xFFFE),
    'port': (1, 65535),
    'counts_per_rev': (1, 1 << 24),
    'status_rate_hz': (1, 10000),
    'board_command_timeout_ms': (1, 10000),
    'session_timeout_ms': (10, 60000),
    'max_current': (0.01, 100.0),
    'max_duty': (0.0, 1.0),
    'max_voltage': (0.1, BOARD_RATED_VOLTAGE),
    'joint_min': (-100.0, 100.0),
    'joint_max': (-100.0, 100.0),
    'wiring_limit': (0.1, math.inf),
    'reference_angle': (-100.0, 100.0),
}
_SIGNS = ('rotor_direction', 'hypo_direction', 'reference_direction')
_DEFAULTS: dict[str, Any] = {
    'address': '',
    'port': 47001,
    'counts_per_rev': 8192,
    'status_rate_hz': 1000,
    'board_command_timeout_ms': 50,
    'session_timeout_ms': 500,
    'wiring_limit': math.inf,
    'reference_angle': 0.0,
    'reference_direction': -1,
}


def _board(name: str, raw: Any, source: str) -> BoardConfig:
    where = f'{source}: boards.{name}'
    if not isinstance(raw, dict):
        raise ConfigError(f'{where}: expected a mapping, got {type(raw).__name__}')
    known = {f.name for f in fields(BoardConfig)} - {'name'}
    unknown = sorted(set(raw) - known)
    if unknown:
        raise ConfigError(f'{where}: unknown key(s) {unknown}; allowed: {sorted(known)}')
    values: dict[str, Any] = {'name': name}
    for key in sorted(known):
        if key not in raw:
            if key in _DEFAULTS:
                values[key] = _DEFAULTS[key]
                continue
            raise ConfigError(f'{where}: missing key {key!r}')
        value = raw[key]
        if key in _RANGES:
            low, high = _RANGES[key]
            if value in ('inf', '.inf'):
                value = math.inf
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ConfigError(f'{where}.{key}: expected a number, got {value!r}')
            if not low <= value <= high:
                raise ConfigError(
                    f'{where}.{key} = {value} is out of range: allowed [{low:g}, {high:g}]'
                )
        elif key in _SIGNS:
            if value not in (1, -1) or isinstance(value, bool):
                raise ConfigError(f'{where}.{key} = {value!r}: allowed +1 or -1')
        values[key] = value
    for key in ('board_id', 'port', 'counts_per_rev', 'status_rate_hz'):
        if int(values[key]) != values[key]:
            raise ConfigError(f'{where}.{key} = {values[key]}: must be an integer')
        values[key] = int(values[key])
    for key in ('board_command_timeout_ms', 'session_timeout_ms'):
        values[key] = int(values[key])
    if values['address']:
        try:
            ipaddress.IPv4Address(values['address'])
        except ValueError:
            raise ConfigError(
                f'{where}.address = {values["address"]!r}: not an IPv4 address'
            ) from None
    if not values['joint_min'] < values['joint_max']:
        raise ConfigError(
            f'{where}: joint_min = {values["joint_min"]} must be < joint_max = '
            f'{values["joint_max"]}'
        )
    if values['wiring_limit'] < max(abs(values['joint_min']), abs(values['joint_max'])):
        raise ConfigError(
            f'{where}.wiring_limit = {values["wiring_limit"]} is inside the joint range '
            f'[{values["joint_min"]}, {values["joint_max"]}]: allowed >= '
            f'{max(abs(values["joint_min"]), abs(values["joint_max"]))}'
        )
    return BoardConfig(**values)


def boards_from_dict(raw: Any, source: str = '<dict>') -> dict[str, BoardConfig]:
    """Validate the parsed boards YAML; returns boards by actuator name, in file order."""
    if not isinstance(raw, dict) or not isinstance(raw.get('boards'), dict) or not raw['boards']:
        raise ConfigError(f'{source}: expected a top-level "boards" mapping with >= 1 board')
    boards = {str(name): _board(str(name), entry, source) for name, entry in raw['boards'].items()}
    ids = [b.board_id for b in boards.values()]
    if len(set(ids)) != len(ids):
        raise ConfigError(f'{source}: board_id values must be unique, got {ids}')
    return boards


def default_path(name: str = 'boards.yaml') -> Path:
    """The shipped config file: source tree first, then the installed share/ folder."""
    local = CONFIG_DIR / name
    if local.exists():
        return local
    try:
        from ament_index_python.packages import get_package_share_directory

        return Path(get_package_share_directory('jimi_hardware')) / 'config' / name
    except (ImportError, LookupError):
        return local


def load_boards(path: str | Path = '') -> dict[str, BoardConfig]:
    """Load and validate a boards YAML ('' = the shipped config/boards.yaml)."""
    file = Path(path) if path else default_path()
    try:
        raw = yaml.safe_load(file.read_text())
    except OSError as exc:
        raise ConfigError(f'boards file {file}: {exc.strerror}') from None
    except yaml.YAMLError as exc:
        raise ConfigError(f'boards file {file}: not valid YAML: {exc}') from None
    return boards_from_dict(raw, str(file))


@dataclass(frozen=True)
class Calibration:
    """Result of the encoder calibration of one board (thesis 8.4.4)."""

    board_id: int
    spring_zero: float  # hypocycloid angle (direction applied) at zero spring torque [rad]
    joint_offset: float  # added to the raw joint angle (4.31) to get the true one [rad]
    board_time: float  # board clock when calibrated [s]; a smaller one later = board rebooted
    created: float  # wall time of the calibration [s since the epoch] (provenance only)


def save_calibrations(path: str | Path, calibrations: dict[str, Calibration]) -> Path:
    """Write (merge into) the calibration YAML; returns the path written."""
    file = Path(path).expanduser()
    existing = load_calibrations(file) if file.exists() else {}
    existing.update(calibrations)
    doc = {
        '# units': 'spring_zero, joint_offset [rad]; board_time [s] board clock; created [s] UNIX',
        'calibrations': {
            name: {
                'board_id': c.board_id,
                'spring_zero': float(c.spring_zero),
                'joint_offset': float(c.joint_offset),
                'board_time': float(c.board_time),
                'created': float(c.created),
            }
            for name, c in existing.items()
        },
    }
    file.parent.mkdir(parents=True, exist_ok=True)
    tmp = file.with_suffix(f'{file.suffix}.{os.getpid()}.tmp')  # two writers never share it
    tmp.write_text(yaml.safe_dump(doc, sort_keys=True))
    tmp.replace(file)  # atomic: a crash never leaves half a calibration file
    return file


def load_calibrations(path: str | Path) -> dict[str, Calibration]:
    """Read a calibration YAML; a missing file is no calibration (empty mapping)."""
    file = Path(path).expanduser()
    if not file.exists():
        return {}
    try:
        raw = yaml.safe_load(file.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ConfigError(f'calibration file {file}: unreadable: {exc}') from None
    entries = raw.get('calibrations') if isinstance(raw, dict) else None
    if not isinstance(entries, dict):
        raise ConfigError(f'calibration file {file}: expected a "calibrations" mapping')
    out = {}
    for name, entry in entries.items():
        try:
            cal = Calibration(
                board_id=int(entry['board_id']),
                spring_zero=float(entry['spring_zero']),
                joint_offset=float(entry['joint_offset']),
                board_time=float(entry.get('board_time', 0.0)),
                created=float(entry.get('created', 0.0)),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise ConfigError(
                f'calibration file {file}: entry {name!r} is invalid ({exc!r})'
            ) from None
        if not (math.isfinite(cal.spring_zero) and math.isfinite(cal.joint_offset)):
            raise ConfigError(f'calibration file {file}: entry {name!r} is not finite')
        out[str(name)] = cal
    return out


def now_wall() -> float:
    """Wall time [s] for calibration provenance (never used for control)."""
    return time.time()
