"""The Vicon stream's latency from a bag: Vicon joint angles against the encoders'.

A bag of the robot moving (hopping, or its joints excited in the harness) holds the encoder
joint angles (`joint_states`, 1 kHz, stamped at sampling) and the Vicon bodies' poses
(`vicon/<body>/pose`, stamped by vicon_bridge at receipt minus its `latency`). The same joint
angle from both differs by the latency the bridge does not compensate yet
(jimi_hardware.vicon_calibration.estimate_latency); the latency to configure is the bridge's
latency during the record (its diagnostics' `latency_s`, else `--recorded-latency`) plus that
shift. Vicon joint angles: hip = theta_thigh - theta_body, knee = theta_shank - theta_thigh.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
import math
from pathlib import Path
from typing import Any

import numpy as np

from jimi_bringup.cli.errors import CliError
from jimi_bringup.plotting.bagread import Table, open_bag
from jimi_bringup.plotting.series import FloatArray
from jimi_hardware.errors import ConfigError
from jimi_hardware.vicon_calibration import LatencyFit, combined_lag, estimate_latency

JOINTS = {'hip': ('body', 'thigh'), 'knee': ('thigh', 'shank')}
"""Each joint's Vicon angle is theta(second) - theta(first)."""
BRIDGE_LATENCY_KEY = 'latency_s'  # vicon_bridge diagnostics value [s]


class ViconLatencyError(CliError):
    """A bag that cannot give the latency; the message says what is missing or wrong."""


@dataclass(frozen=True)
class LatencyReport:
    """The per-joint fits and the latency to configure."""

    fits: list[LatencyFit]
    lag: float  # combined uncompensated latency [s]
    recorded_latency: float  # the bridge's latency during the record [s]
    recorded_latency_source: str  # 'diagnostics' or 'given'

    @property
    def latency(self) -> float:
        """The latency the bridge should use [s]."""
        return self.recorded_latency + self.lag


def _pitch(msg: Any) -> float:
    """A PoseStamped's rotation about -y: the link angle theta in the plane [rad].

    NaN when occluded (the Tracker sends a zero quaternion).
    """
    q = msg.pose.orientation
    x, y, z, w = float(q.x), float(q.y), float(q.z), float(q.w)
    norm2 = x * x + y * y + z * z + w * w
    if not norm2 > 0.25 or not math.isfinite(norm2):
        return math.nan
    # rotation matrix R[0, 2] and R[2, 2] of the normalised quaternion (jimi_estimator.pose)
    return math.atan2(-2.0 * (x * z + w * y) / norm2, 1.0 - 2.0 * (x * x + y * y) / norm2)


def _joint_position(name: str) -> Callable[[Any], float]:
    def extract(msg: Any) -> float:
        names = list(msg.name)
        if name not in names or len(msg.position) != len(names):
            return math.nan
        return float(msg.position[names.index(name)])

    return extract


def _bridge_latency(msg: Any) -> float:
    for status in msg.status:
        if 'vicon_bridge' in status.name:
            for kv in status.values:
                if kv.key == BRIDGE_LATENCY_KEY:
                    try:
                        return float(kv.value)
                    except ValueError:
                        return math.nan
    return math.nan


def _topic(namespace: str, name: str) -> str:
    return '/' + '/'.join(p for p in (namespace.strip('/'), name) if p)


def _seconds(table: Table, t0_ns: int) -> FloatArray:
    return (table.stamps_ns - t0_ns).astype(np.float64) * 1e-9


def _unwrap_difference(a: FloatArray, b: FloatArray) -> FloatArray:
    """The angle b - a [rad], unwrapped along time (link angles come wrapped to +-pi)."""
    d = np.angle(np.exp(1j * (b - a)))
    good = np.isfinite(d)
    d[good] = np.unwrap(d[good])
    return d


def measure_latency(
    bag: str | Path,
    *,
    namespace: str = '',
    joints: tuple[str, ...] = ('hip', 'knee'),
    max_lag: float = 0.05,
    recorded_latency: float | None = None,
) -> LatencyReport:
    """Estimate the latency from the bag (module docstring); ViconLatencyError if it cannot."""
    unknown = [j for j in joints if j not in JOINTS]
    if unknown or not joints:
        raise ViconLatencyError(f'joints {list(joints)}: allowed a subset of {list(JOINTS)}')
    js = _topic(namespace, 'joint_states')
    poses = {body: _topic(namespace, f'vicon/{body}/pose') for body in ('body', 'thigh', 'shank')}
    diagnostics = _topic(namespace, 'diagnostics')
    requests: dict[str, dict[str, Callable[[Any], float]]] = {
        js: {j: _joint_position(j) for j in joints},
        diagnostics: {'latency': _bridge_latency},
    }
    requests.update({topic: {'theta': _pitch} for topic in poses.values()})
    with open_bag(bag) as opened:
        tables = opened.read(requests, keep_all=[diagnostics])
    needed = [js, *sorted({poses[b] for j in joints for b in JOINTS[j]})]
    missing = [t for t in needed if t not in tables or len(tables[t]) < 2]
    if missing:
        raise ViconLatencyError(
            f'{bag}: no messages on {missing} (record joint_states and vicon/*/pose together, '
            'e.g. jimi bag record --profile vicon)'
        )
    for topic in needed:
        if tables[topic].time_source != 'header':
            raise ViconLatencyError(
                f'{bag}: {topic} has no header stamps: the latency needs the stamps of the '
                'data, not the times the recorder received them'
            )
    if recorded_latency is None:
        values = tables[diagnostics].columns['latency'] if diagnostics in tables else None
        seen = values[np.isfinite(values)] if values is not None else np.empty(0)
        if seen.size == 0:
            raise ViconLatencyError(
                f'{bag}: no vicon_bridge diagnostics with {BRIDGE_LATENCY_KEY}: give the '
                "bridge's latency during the record with --recorded-latency S"
            )
        if float(np.ptp(seen)) > 1e-6:
            raise ViconLatencyError(
                f"{bag}: the bridge's latency changed during the record ({seen.min():.5f} to "
                f'{seen.max():.5f} s): record one setting'
            )
        recorded, source = float(seen[-1]), 'diagnostics'
    else:
        recorded, source = float(recorded_latency), 'given'
    t0 = min(int(tables[t].stamps_ns[0]) for t in needed)
    theta = {}
    for body, topic in poses.items():
        if topic in tables:
            theta[body] = (_seconds(tables[topic], t0), tables[topic].columns['theta'])
    t_enc = _seconds(tables[js], t0)
    fits = []
    for joint in joints:
        first, second = JOINTS[joint]
        t_a, th_a = theta[first]
        t_b, th_b = theta[second]
        # the bridge stamps every body of a frame alike: pair the bodies by stamp
        common, ia, ib = np.intersect1d(t_a, t_b, assume_unique=False, return_indices=True)
        if common.size < 2:
            raise ViconLatencyError(
                f'{bag}: vicon/{first}/pose and vicon/{second}/pose share no stamps: the '
                f'{joint} angle needs both bodies of the same frames'
            )
        q_vicon = _unwrap_difference(th_a[ia], th_b[ib])
        q_enc = tables[js].columns[joint]
        good = np.isfinite(q_enc)
        try:
            fits.append(
                estimate_latency(joint, t_enc[good], q_enc[good], common, q_vicon, max_lag)
            )
        except ConfigError as exc:  # CalibrationError included: the reason is the message
            raise ViconLatencyError(f'{bag}: {exc}') from None
    return LatencyReport(fits, combined_lag(fits), recorded, source)
