"""What the robot identification reads: both actuators' status and the floating base.

The base (hip position and torso angle, the model's q[0:3]) comes from the three Vicon body
poses, each carried to the hip through the description's link geometry and the encoder joint
angles, and averaged: three independent measurements of one base, whose noise is then
sqrt(3) smaller before it is differentiated twice. The Vicon frames sit at the description's
link CoM frames (what the lab's Vicon subject defines), a geometric offset; the identified
inertial CoM may differ from it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from jimi_description.params import ACTUATOR_NAMES, RobotParams
from jimi_estimator.bag_io import open_bag, read_actuator_states
from jimi_estimator.errors import BagError, IdentificationError
from jimi_estimator.pose import BODIES, pose_from_quaternion

FloatArray = NDArray[np.float64]
POSE_STAMPED = 'geometry_msgs/msg/PoseStamped'


@dataclass(frozen=True)
class ActuatorSamples:
    """One actuator's received status samples (jimi_msgs/ActuatorState fields)."""

    t: FloatArray  # stamps [s], strictly increasing
    rotor_angle: FloatArray  # theta_r [rad]
    spring_deflection: FloatArray  # theta_e [rad]
    motor_current: FloatArray  # [A]
    applied_voltage: FloatArray  # [V]

    def joint_angle(self, G_er: float, G_je: float) -> FloatArray:
        """theta_j = (theta_r / G_er - theta_e) / G_je [rad] (4.31)."""
        out: FloatArray = (self.rotor_angle / G_er - self.spring_deflection) / G_je
        return out


@dataclass(frozen=True)
class BaseSamples:
    """The floating base: hip position and torso angle at the Vicon capture times."""

    t: FloatArray  # capture stamps [s], strictly increasing
    x_hip: FloatArray  # [m], world
    z_hip: FloatArray  # [m], world
    theta_body: FloatArray  # [rad], thesis CCW positive


@dataclass(frozen=True)
class RobotRecord:
    """One record of the robot for the identification."""

    actuators: dict[str, ActuatorSamples]
    base: BaseSamples
    source: str = ''
    vicon_lag: float = 0.0  # [s] removed from the Vicon stamps (vicon_lag()), 0 if not found


@dataclass(frozen=True)
class BodyPoses:
    """One Vicon body's poses in the sagittal plane (its CoM frame)."""

    t: FloatArray  # capture stamps [s]
    x: FloatArray  # [m]
    z: FloatArray  # [m]
    theta: FloatArray  # link angle [rad]


def _axis(theta: FloatArray) -> tuple[FloatArray, FloatArray]:
    """World (x, z) of a link's local z axis at angle theta: (-sin, cos)."""
    return -np.sin(theta), np.cos(theta)


def base_from_poses(
    poses: dict[str, BodyPoses],
    actuators: dict[str, ActuatorSamples],
    robot: RobotParams,
) -> BaseSamples:
    """The base from every Vicon body seen, on the body's frames (module docstring)."""
    if 'body' not in poses:
        raise IdentificationError(f'no Vicon pose of the torso (body); bodies: {sorted(poses)}')
    t = poses['body'].t
    joints = {}
    for name in ACTUATOR_NAMES:
        a, p = actuators[name], robot.actuators[name]
        joints[name] = np.interp(t, a.t, a.joint_angle(p.G_er, p.G_je))
    hip_angle, knee_angle = joints['hip'], joints['knee']
    estimates = []
    for body, pose in poses.items():
        x, z, th = (np.interp(t, pose.t, y) for y in (pose.x, pose.z, pose.theta))
        if body == 'body':
            th_b = th
            ux, uz = _axis(th)
            hx, hz = x - robot.body.a * ux, z - robot.body.a * uz
        elif body == 'thigh':
            th_b = th - hip_angle
            ux, uz = _axis(th)
            hx, hz = x + robot.thigh.b * ux, z + robot.thigh.b * uz
        else:  # shank: up the shank to the knee, up the thigh to the hip
            th_b = th - hip_angle - knee_angle
            ux, uz = _axis(th)
            tx, tz = _axis(th - knee_angle)
            hx = x + robot.shank.b * ux + robot.thigh.length * tx
            hz = z + robot.shank.b * uz + robot.thigh.length * tz
        estimates.append((hx, hz, th_b))
    stack = np.array(estimates)  # (bodies, 3, samples)
    mean = stack.mean(axis=0)
    return BaseSamples(t=t, x_hip=mean[0], z_hip=mean[1], theta_body=mean[2])


def _is_vicon_pose(topic: str, msgtype: str) -> bool:
    parts = topic.strip('/').split('/')
    return (
        msgtype == POSE_STAMPED and len(parts) == 3 and parts[0] == 'vicon' and parts[1] in BODIES
    )


def has_vicon_poses(bag: Path | str) -> bool:
    """Whether a bag has a `vicon/<body>/pose` topic with messages."""
    with open_bag(bag) as reader:
        return any(
            _is_vicon_pose(c.topic, c.msgtype) and c.msgcount > 0 for c in reader.connections
        )


VICON_JOINTS = {'hip': ('body', 'thigh'), 'knee': ('thigh', 'shank')}
MAX_LAG = 0.03  # [s] searched either way
LAG_STEP = 2.5e-4  # [s]


def vicon_lag(
    poses: dict[str, BodyPoses], actuators: dict[str, ActuatorSamples], robot: RobotParams
) -> float | None:
    """How late the Vicon stamps are against the encoders' [s] (None: no two bodies moved).

    The same joint angle from the Vicon bodies (theta of the link below minus the link above)
    and from the encoders differs by a constant offset and by the time the bridge's latency
    setting leaves uncompensated: the lag minimizing their difference, over both joints.
    Base and joint angles a few ms apart would load the rigid-body rows with a phantom torque.
    """
    pairs = []
    for name, (upper, lower) in VICON_JOINTS.items():
        if upper not in poses or lower not in poses:
            continue
        a, p = actuators[name], robot.actuators[name]
        t = poses[upper].t
        q_vicon = np.interp(t, poses[lower].t, poses[lower].theta) - poses[upper].theta
        if float(np.std(q_vicon)) < 0.02:  # [rad] the joint hardly moved
            continue
        pairs.append((t, q_vicon, a.t, a.joint_angle(p.G_er, p.G_je)))
    if not pairs:
        return None
    lags = np.arange(-MAX_LAG, MAX_LAG + LAG_STEP / 2, LAG_STEP)

    def cost(lag: float) -> float:
        total = 0.0
        for t, q_vicon, t_enc, q_enc in pairs:
            inside = (t > t_enc[0] + MAX_LAG) & (t < t_enc[-1] - MAX_LAG)
            d = q_vicon[inside] - np.interp(t[inside] - lag, t_enc, q_enc)
            total += float(np.var(d))
        return total

    return float(min(lags, key=cost))


def read_vicon_poses(bag: Path | str) -> dict[str, BodyPoses]:
    """Every `vicon/<body>/pose` of a bag, occluded and invalid poses dropped."""
    path = Path(bag)
    rows: dict[str, list[tuple[float, float, float, float]]] = {}
    with open_bag(path) as reader:
        conns = [c for c in reader.connections if _is_vicon_pose(c.topic, c.msgtype)]
        for conn, _stamp, raw in reader.messages(connections=conns):
            msg: Any = reader.deserialize(raw, conn.msgtype)
            body = conn.topic.strip('/').split('/')[1]
            o, p = msg.pose.orientation, msg.pose.position
            if o.x * o.x + o.y * o.y + o.z * o.z + o.w * o.w < 0.25:
                continue  # occluded: the Tracker's zeros
            t = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
            pose = pose_from_quaternion(
                body, t, np.array([p.x, p.y, p.z]), np.array([o.x, o.y, o.z, o.w])
            )
            rows.setdefault(body, []).append((pose.t, pose.x, pose.z, pose.theta))
    out = {}
    for body, values in rows.items():
        a = np.array(values)
        a = a[np.argsort(a[:, 0], kind='stable')]
        keep = np.concatenate([[True], np.diff(a[:, 0]) > 0])
        a = a[keep]
        out[body] = BodyPoses(a[:, 0], a[:, 1], a[:, 2], np.unwrap(a[:, 3]))
    return out


def read_robot_record(
    bag: Path | str,
    robot: RobotParams,
    progress: Callable[[int, int], None] | None = None,
) -> RobotRecord:
    """Both actuators' states and the Vicon base of a bag (recorded with the sysid profile)."""
    states = read_actuator_states(bag, None, progress)
    actuators = {}
    for name in ACTUATOR_NAMES:
        if name not in states:
            raise BagError(f'{bag}: no actuators/{name}/state: found {sorted(states)}')
        r = states[name]
        keep = np.isfinite(r.rotor_angle + r.spring_deflection + r.motor_current)
        keep &= np.isfinite(r.applied_voltage)
        keep[1:] &= np.diff(r.t) > 0
        actuators[name] = ActuatorSamples(
            r.t[keep], r.rotor_angle[keep], r.spring_deflection[keep],
            r.motor_current[keep], r.applied_voltage[keep],
        )  # fmt: skip
    poses = read_vicon_poses(bag)
    if not poses:
        raise BagError(
            f'{bag}: no vicon/<body>/pose topic: the robot identification needs the Vicon '
            'poses (record profile sysid records them)'
        )
    lag = vicon_lag(poses, actuators, robot) or 0.0
    poses = {b: replace(p, t=p.t - lag) for b, p in poses.items()}
    return RobotRecord(actuators, base_from_poses(poses, actuators, robot), str(bag), lag)
