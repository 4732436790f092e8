"""Vicon calibration: the backboard frame from its markers, and the stream's latency.

**Frame** (tilt theta_B, yaw, origin of jimi_hardware.vicon_frames.ViconToWorld). Four markers
sit on the backboard at the corners of a rectangle, `width` along its bottom edge (the robot's
+x, to the right when facing the board) and `height` up the board (thesis 7.2: 1.70 m x 1.00 m).
The bottom edge gives x_w, the edges up the board give z_w (made orthogonal to x_w); with
x_w level in the Vicon frame, yaw = atan2(x_w.y, x_w.x) and theta_B is the lean of z_w from
the Vicon vertical. The origin follows from where the bottom-left marker is in `world`
(`bottom_left`, measured once with a tape: along the floor line, in front of the board, above
the floor). Every marker is used: the origin is the mean over the four of
p_vicon - vicon_R_world p_world.

**Latency**. The bridge stamps a pose at receipt minus its configured latency; the board
samples are stamped on the host's clock through the boards' clock pair. A joint angle seen by
Vicon (hip = theta_thigh - theta_body, knee = theta_shank - theta_thigh) and the same angle
from the encoders then differ by a time shift: the latency the bridge does not yet compensate.
`estimate_latency` finds the shift that best fits q_encoder(t - lag) = a q_vicon(t) + c at the
Vicon stamps t (least squares in a, c at each lag, a parabola through the best three lags; the
1 kHz encoder angle is the one interpolated: interpolating the noisy Vicon samples would
average their noise unevenly across lags and bias the shift), and
refuses a record in which the joints barely move, a gain that is not near 1 (a wrong sign is
a wrong rotor direction) or a shift at the edge of the search.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
import math
from pathlib import Path
import time
from typing import Any

import numpy as np
import yaml

from jimi_hardware.errors import ConfigError
from jimi_hardware.vicon_frames import FloatArray, ViconToWorld, rot_x, rot_z

MARKERS = ('bottom_left', 'bottom_right', 'top_left', 'top_right')
"""The backboard markers' roles, in the order of the bridge's `backboard_markers` names."""
DEFAULT_MARKER_NAMES = ('backboard_bl', 'backboard_br', 'backboard_tl', 'backboard_tr')
"""Their Vicon object names by default (single-marker objects in Tracker), in MARKERS order."""


class CalibrationError(ConfigError):
    """A record or a marker set that cannot calibrate; the message says what is wrong."""


@dataclass(frozen=True)
class Backboard:
    """The nominal marker rectangle and where its bottom-left marker is in `world`."""

    width: float = 1.70  # bottom-left to bottom-right marker [m] (thesis 7.2)
    height: float = 1.00  # bottom-left to top-left marker, up the board [m]
    # world position of the bottom-left marker [m]: x along the floor line from the origin, y
    # the board's distance behind the robot's plane (world +y is into the board), z above floor
    bottom_left: tuple[float, float, float] = (-0.85, 0.0, 0.10)
    tolerance: float = 0.02  # largest marker misfit accepted [m]

    def __post_init__(self) -> None:
        """Refuse sizes and positions out of range."""
        for name, value in (('width', self.width), ('height', self.height)):
            if not 0.1 <= value <= 10.0:
                raise ConfigError(f'backboard {name} = {value} m: allowed [0.1, 10]')
        if len(self.bottom_left) != 3 or not all(math.isfinite(v) for v in self.bottom_left):
            raise ConfigError(f'bottom_left = {self.bottom_left}: expected 3 finite values [m]')
        if not 1e-4 <= self.tolerance <= 0.5:
            raise ConfigError(f'tolerance = {self.tolerance} m: allowed [0.0001, 0.5]')

    def world_positions(self) -> dict[str, FloatArray]:
        """Each marker's nominal position in `world` [m]."""
        bl = np.asarray(self.bottom_left, dtype=float)
        right, up = np.array([self.width, 0.0, 0.0]), np.array([0.0, 0.0, self.height])
        return {
            'bottom_left': bl,
            'bottom_right': bl + right,
            'top_left': bl + up,
            'top_right': bl + right + up,
        }


@dataclass(frozen=True)
class FrameFit:
    """The backboard frame fitted to its markers, with the checks that judged it."""

    transform: ViconToWorld
    width: float  # measured, mean of the bottom and top edges [m]
    height: float  # measured, mean of the two sides [m]
    edge_slope: float  # bottom edge's rise in the Vicon frame [rad] (the model needs ~0)
    misfit: float  # largest distance of a marker from its nominal place after the fit [m]

    def summary(self) -> str:
        """One line for a log or a service response."""
        t = self.transform
        origin = ', '.join(f'{v:.4f}' for v in t.origin)
        return (
            f'backboard_tilt {t.tilt:.4f} rad, yaw {t.yaw:.4f} rad, origin [{origin}] m; '
            f'markers {self.width:.3f} x {self.height:.3f} m, misfit {self.misfit * 1e3:.1f} mm'
        )


def _unit(v: FloatArray, what: str) -> FloatArray:
    n = float(np.linalg.norm(v))
    if n < 1e-6:
        raise CalibrationError(f'{what}: markers coincide')
    return v / n


def fit_frame(markers_vicon: Mapping[str, FloatArray], board: Backboard) -> FrameFit:
    """Tilt, yaw and origin from the four markers' Vicon positions [m] (module docstring)."""
    missing = [m for m in MARKERS if m not in markers_vicon]
    if missing:
        raise CalibrationError(f'backboard markers not seen: {missing} (of {list(MARKERS)})')
    p = {m: np.asarray(markers_vicon[m], dtype=float) for m in MARKERS}
    if not all(np.all(np.isfinite(v)) and v.shape == (3,) for v in p.values()):
        raise CalibrationError('backboard markers: expected 3 finite coordinates each [m]')
    bottom, top = p['bottom_right'] - p['bottom_left'], p['top_right'] - p['top_left']
    left, right = p['top_left'] - p['bottom_left'], p['top_right'] - p['bottom_right']
    width = 0.5 * float(np.linalg.norm(bottom) + np.linalg.norm(top))
    height = 0.5 * float(np.linalg.norm(left) + np.linalg.norm(right))
    for name, measured, nominal in (
        ('width', width, board.width),
        ('height', height, board.height),
    ):
        if abs(measured - nominal) > board.tolerance:
            raise CalibrationError(
                f'backboard markers are {measured:.3f} m in {name}, the board says '
                f'{nominal:.3f} m (+-{board.tolerance} m): wrong marker names or order '
                f'(expected {list(MARKERS)}), or a marker moved'
            )
    x_w = _unit(bottom + top, 'bottom edge')
    z_w = left + right
    z_w = _unit(z_w - float(z_w @ x_w) * x_w, 'board side')
    if z_w[2] <= 0.0:
        raise CalibrationError(
            'the top markers are below the bottom ones: wrong marker names or order '
            f'(expected {list(MARKERS)})'
        )
    edge_slope = math.asin(max(-1.0, min(1.0, float(x_w[2]))))
    if abs(edge_slope) > 0.035:
        raise CalibrationError(
            f'the bottom markers are not level: the edge rises {edge_slope:.3f} rad in the Vicon '
            'frame (allowed 0.035: the frame model is a yaw and a lean only); level the board or '
            'the markers, or check the Vicon frame is z up'
        )
    yaw = math.atan2(float(x_w[1]), float(x_w[0]))
    z_board = rot_z(-yaw) @ z_w  # (~0, sin theta_B, cos theta_B)
    tilt = math.atan2(float(z_board[1]), float(z_board[2]))
    vicon_R_world = rot_z(yaw) @ rot_x(-tilt)
    corners = board.world_positions()
    origin = np.mean([p[m] - vicon_R_world @ corners[m] for m in MARKERS], axis=0)
    transform = ViconToWorld(tilt, yaw, (float(origin[0]), float(origin[1]), float(origin[2])))
    world_R_vicon = transform.world_rotation
    misfit = max(
        float(np.linalg.norm(world_R_vicon @ (p[m] - origin) - corners[m])) for m in MARKERS
    )
    if misfit > board.tolerance:
        raise CalibrationError(
            f'a backboard marker is {misfit * 1e3:.1f} mm from its place in the fitted frame '
            f'(allowed {board.tolerance * 1e3:.0f} mm): the markers are not a flat rectangle'
        )
    return FrameFit(transform, width, height, edge_slope, misfit)


@dataclass(frozen=True)
class LatencyFit:
    """The time shift between one joint's Vicon and encoder angles."""

    joint: str
    lag: float  # latency the bridge does not compensate yet [s] (> 0: poses stamped too late)
    gain: float  # a of q_encoder = a q_vicon + c (+1 when the signs agree)
    offset: float  # c [rad]: encoder zero minus the Vicon bodies' angle
    rms: float  # residual at the best lag [rad]
    motion: float  # standard deviation of the encoder angle over the record [rad]
    samples: int


GRID = 1e-3  # lag search step is half of this [s]
MIN_MOTION = 0.02  # [rad] standard deviation the joint must move by


def estimate_latency(
    joint: str,
    t_encoder: FloatArray,
    q_encoder: FloatArray,
    t_vicon: FloatArray,
    q_vicon: FloatArray,
    max_lag: float = 0.05,
) -> LatencyFit:
    """The lag in q_encoder(t) = a q_vicon(t + lag) + c (module docstring); stamps in [s]."""
    t_encoder, q_encoder = np.asarray(t_encoder, float), np.asarray(q_encoder, float)
    t_vicon, q_vicon = np.asarray(t_vicon, float), np.asarray(q_vicon, float)
    if not 0.001 <= max_lag <= 1.0:
        raise ConfigError(f'max_lag = {max_lag} s: allowed [0.001, 1]')
    start = max(t_encoder.min(initial=math.inf), t_vicon.min(initial=math.inf)) + max_lag
    end = min(t_encoder.max(initial=-math.inf), t_vicon.max(initial=-math.inf)) - max_lag
    if not end - start >= 1.0:
        raise CalibrationError(
            f'{joint}: the encoder and Vicon records overlap {max(end - start, 0.0):.2f} s '
            '(needs 1 s more than twice max_lag): record both, the bridge and the driver, '
            'together'
        )
    order = np.argsort(t_encoder, kind='stable')
    te, qe = t_encoder[order], q_encoder[order]
    inside = (t_vicon >= start) & (t_vicon <= end) & np.isfinite(q_vicon)
    tv, qv = t_vicon[inside], q_vicon[inside]
    motion = float(np.std(np.interp(tv, te, qe)))
    if motion < MIN_MOTION:
        raise CalibrationError(
            f'{joint}: the joint barely moved (std {motion:.4f} rad, needs {MIN_MOTION}): '
            'excite the joints in the harness or hop while recording'
        )
    v = qv - qv.mean()
    vv = float(v @ v)
    lags = np.arange(-max_lag, max_lag + 0.5 * GRID, 0.5 * GRID)
    cost = np.empty(lags.size)
    fits = []
    for k, lag in enumerate(lags):
        e = np.interp(tv - lag, te, qe)
        em = e - e.mean()
        a = float(em @ v) / vv if vv > 0.0 else 0.0
        cost[k] = float(em @ em) - a * float(em @ v)
        fits.append((a, float(e.mean() - a * qv.mean())))
    best = int(np.argmin(cost))
    if best in (0, lags.size - 1):
        raise CalibrationError(
            f'{joint}: the best shift is at the edge of the search (+-{max_lag} s): the clocks '
            'of the bridge and the driver disagree, or the record is not of one run'
        )
    c0, c1, c2 = cost[best - 1 : best + 2]
    curvature = c0 - 2.0 * c1 + c2
    step = 0.5 * (c0 - c2) / curvature if curvature > 0.0 else 0.0
    lag = float(lags[best] + step * (lags[1] - lags[0]))
    gain, offset = fits[best]
    if not 0.8 <= gain <= 1.25:
        direction = (
            'the encoder counts against the Vicon: rotor_direction (or hypo_direction) is wrong'
            if gain < 0.0
            else 'the Vicon bodies and the encoders disagree on the angle'
        )
        raise CalibrationError(
            f'{joint}: encoder angle = {gain:.3f} x Vicon angle (allowed 0.8 to 1.25): {direction}'
        )
    rms = math.sqrt(max(float(cost[best]), 0.0) / tv.size)
    return LatencyFit(joint, lag, gain, offset, rms, motion, int(tv.size))


def combined_lag(fits: list[LatencyFit]) -> float:
    """The joints' lags weighted by how much each moved relative to its residual [s]."""
    if not fits:
        raise CalibrationError('no joint to estimate the latency from')
    weights = np.array([(f.motion / max(f.rms, 1e-6)) ** 2 for f in fits])
    return float(np.average([f.lag for f in fits], weights=weights))


@dataclass(frozen=True)
class StoredCalibration:
    """What a Vicon calibration file holds (either part may be missing)."""

    transform: ViconToWorld | None
    latency: float | None  # [s]
    path: Path


def load_calibration(path: str | Path) -> StoredCalibration | None:
    """The calibration at `path` ('~' expanded), None if there is no such file."""
    file = Path(path).expanduser()
    if not file.is_file():
        return None
    try:
        data = yaml.safe_load(file.read_text()) or {}
        if not isinstance(data, dict):
            raise TypeError('not a mapping')
        transform = None
        if 'backboard_tilt' in data:
            origin = tuple(float(v) for v in data['origin'])
            if len(origin) != 3:
                raise ValueError(f'origin {origin} is not 3 values')
            transform = ViconToWorld(
                float(data['backboard_tilt']),
                float(data['yaw']),
                (origin[0], origin[1], origin[2]),
            )
        latency = float(data['latency']) if 'latency' in data else None
    except (OSError, yaml.YAMLError, TypeError, ValueError, KeyError) as exc:
        raise ConfigError(
            f'{file}: not a Vicon calibration file ({exc}); expected backboard_tilt, yaw, '
            'origin [m] and/or latency [s]'
        ) from None
    if latency is not None and not 0.0 <= latency <= 1.0:
        raise ConfigError(f'{file}: latency = {latency} s is out of range: allowed [0, 1]')
    return StoredCalibration(transform, latency, file)


def save_calibration(
    path: str | Path, transform: ViconToWorld | None = None, latency: float | None = None
) -> Path:
    """Write the given parts into `path`, keeping the parts already there; returns the path."""
    file = Path(path).expanduser()
    old = load_calibration(file)
    transform = transform or (old.transform if old else None)
    latency = latency if latency is not None else (old.latency if old else None)
    data: dict[str, Any] = {}
    if transform is not None:
        data.update(
            backboard_tilt=transform.tilt, yaw=transform.yaw, origin=list(transform.origin)
        )
    if latency is not None:
        data['latency'] = latency
    data['written'] = time.strftime('%Y-%m-%dT%H:%M:%S%z')
    file.parent.mkdir(parents=True, exist_ok=True)
    header = '# Vicon calibration (vicon_bridge ~/calibrate_frame, jimi vicon latency --write)\n'
    file.write_text(header + yaml.safe_dump(data, sort_keys=False))
    return file
