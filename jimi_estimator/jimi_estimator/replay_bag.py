"""Offline replay of a recorded run through the robot state estimator core.

`python -m jimi_estimator.replay_bag BAG [key=value ...]` reads vicon/<body>/pose and
joint_states in the order the recorder received them (its log time = arrival time), asks the
core for the state at every ground-truth stamp when it arrived, and prints the error against
/simulator/ground_truth/robot_state (RMS / max) and the contact agreement. key=value set
StateConfig fields (e.g. grf_std=500). Same figures as a closed-loop run, in seconds.
"""

from __future__ import annotations

from dataclasses import fields
from pathlib import Path
import sys
from types import SimpleNamespace
from typing import Any

import numpy as np

from jimi_description.params import load_robot
from jimi_estimator.conversions import fill_robot_state, pose_from_quaternion
from jimi_estimator.errors import MeasurementError
from jimi_estimator.robot_state import RobotStateEstimator, StateConfig

FIELDS = (
    'com_x', 'com_z', 'com_x_rate', 'com_z_rate', 'theta_body', 'theta_body_rate',
    'hip_rate', 'knee_rate', 'foot_z', 'foot_x_rate', 'foot_z_rate',
)  # fmt: skip
_VICON = {f'/vicon/{b}/pose': b for b in ('body', 'thigh', 'shank')}
_TRUTH = '/simulator/ground_truth/robot_state'


def _stamp(msg: Any) -> float:
    return float(msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec)


def load_events(bag: Path) -> list[tuple[float, str, Any]]:
    """(arrival time [s], topic, message) of the estimator's inputs and the truth."""
    from rosbags.highlevel import AnyReader

    out: list[tuple[float, str, Any]] = []
    with AnyReader([bag]) as reader:
        topics = {'/joint_states', _TRUTH, *_VICON}
        conns = [c for c in reader.connections if c.topic in topics]
        for conn, t, raw in reader.messages(connections=conns):
            out.append((t * 1e-9, conn.topic, reader.deserialize(raw, conn.msgtype)))
    return out


class _Row(SimpleNamespace):
    """Attribute bag that fill_robot_state can write into (a RobotState look-alike)."""

    def __init__(self) -> None:
        super().__init__(header=SimpleNamespace(stamp=SimpleNamespace()))


def replay(events: list[tuple[float, str, Any]], config: StateConfig, robot: str = 'design'):
    """Feed the events through a fresh core; (estimate rows, truth rows), equal length."""
    core = RobotStateEstimator(load_robot(robot), config)
    est_rows, truth_rows = [], []
    for _, topic, msg in events:
        try:
            if topic == '/joint_states':
                names = list(msg.name)
                i_h, i_k = names.index('hip'), names.index('knee')
                rates = (
                    np.array([msg.velocity[i_h], msg.velocity[i_k]]) if len(msg.velocity) else None
                )
                eff = np.array([msg.effort[i_h], msg.effort[i_k]]) if len(msg.effort) else None
                core.add_joints(_stamp(msg), msg.position[i_h], msg.position[i_k], rates, eff)
            elif topic in _VICON:
                p, o = msg.pose.position, msg.pose.orientation
                pose = pose_from_quaternion(
                    _VICON[topic], _stamp(msg), np.array([p.x, p.y, p.z]),
                    np.array([o.x, o.y, o.z, o.w]),
                )  # fmt: skip
                core.add_pose(pose)
            else:
                est = core.estimate(_stamp(msg))
                if est is not None:
                    est_rows.append(fill_robot_state(_Row(), est))
                    truth_rows.append(msg)
        except MeasurementError:
            continue
    return est_rows, truth_rows


def compare(est_rows: list[Any], truth_rows: list[Any]) -> dict[str, tuple[float, float]]:
    """Per field (RMS, max) of estimate - truth, plus ('contact', (disagreement, n))."""
    out: dict[str, tuple[float, float]] = {}
    for name in FIELDS:
        pairs = zip(est_rows, truth_rows, strict=True)
        d = np.array([getattr(e, name) - getattr(g, name) for e, g in pairs])
        out[name] = (float(np.sqrt(np.mean(d**2))), float(np.max(np.abs(d))))
    ce = np.array([e.contact for e in est_rows])
    cg = np.array([g.contact for g in truth_rows])
    out['contact'] = (float(np.mean(ce != cg)), float(len(ce)))
    return out


def main(argv: list[str] | None = None) -> None:
    """Replay a bag (argv: BAG [key=value ...]) and print the comparison."""
    args = sys.argv[1:] if argv is None else argv
    types = {f.name: f.type for f in fields(StateConfig)}
    kwargs: dict[str, Any] = {}
    for arg in args[1:]:
        key, value = arg.split('=', 1)
        kind = types[key]
        kwargs[key] = (
            value
            if kind in ('str', str)
            else (int(value) if kind in ('int', int) else float(value))
        )
    rows = replay(load_events(Path(args[0])), StateConfig(**kwargs))
    for name, (rms, peak) in compare(*rows).items():
        if name == 'contact':
            print(f'contact disagreement {rms:.4f} n {int(peak)}')
        else:
            print(f'{name:16s} rms err {rms:.4f}  max {peak:.3f}')


if __name__ == '__main__':
    main()
