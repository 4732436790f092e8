"""Message <-> core conversions of jimi_estimator (the one place that knows both sides)."""

from __future__ import annotations

from array import array
import math
from typing import Any, NamedTuple

import numpy as np

from jimi_description.params import PHI_NAMES, HypoSeaParams
from jimi_estimator.derived_quantities import RobotStateEstimate
from jimi_estimator.errors import MeasurementError
from jimi_estimator.filters import Counters, Estimate, Measurement
from jimi_estimator.pose import Pose, pose_from_quaternion

_NAMES = list(PHI_NAMES)


class JointSample(NamedTuple):
    """The hip and knee of a sensor_msgs/JointState."""

    t: float  # stamp [s]
    hip: float  # [rad]
    knee: float  # [rad]
    rates: np.ndarray | None  # (hip, knee) [rad/s], None if the message has no velocities


def stamp_to_seconds(stamp: Any) -> float:
    """builtin_interfaces/Time -> float seconds."""
    return float(stamp.sec) + 1e-9 * float(stamp.nanosec)


def seconds_to_stamp(t: float, stamp: Any) -> Any:
    """Fill a builtin_interfaces/Time from float seconds (t >= 0); returns it."""
    sec = math.floor(t)
    nsec = round((t - sec) * 1e9)
    if nsec >= 1_000_000_000:
        sec, nsec = sec + 1, nsec - 1_000_000_000
    stamp.sec, stamp.nanosec = sec, nsec
    return stamp


def measurement_from_state(msg: Any) -> Measurement:
    """jimi_msgs/ActuatorState -> filter Measurement (stamp from the header)."""
    return Measurement(
        t=stamp_to_seconds(msg.header.stamp),
        current=float(msg.motor_current),
        rotor_angle=float(msg.rotor_angle),
        deflection=float(msg.spring_deflection),
        voltage=float(msg.applied_voltage),
        rotor_velocity=float(msg.rotor_velocity),
    )


def fill_estimate(
    msg: Any,
    name: str,
    kind: int,
    est: Estimate,
    params: HypoSeaParams,
    std: dict[str, float],
    counters: Counters,
) -> Any:
    """Fill a jimi_msgs/HypoSeaEstimate from a filter Estimate; returns msg."""
    seconds_to_stamp(est.t, msg.header.stamp)
    msg.name = name
    msg.filter = kind
    # numpy float64 arrays / array('d') take the generated setters' fast paths (1 kHz)
    msg.state = np.asarray(est.x, dtype=np.float64)
    msg.state_covariance = np.asarray(est.P, dtype=np.float64).reshape(16)
    msg.effort = np.asarray(est.psi, dtype=np.float64)
    msg.effort_variance = np.asarray(est.psi_var, dtype=np.float64)
    msg.joint_torque = float(est.joint_torque)
    msg.joint_torque_variance = float(est.joint_torque_var)
    msg.parameter_names = _NAMES
    msg.parameters = array('d', [getattr(params, n) for n in PHI_NAMES])
    msg.parameter_std = array('d', [std.get(n, 0.0) for n in PHI_NAMES])
    nan = float('nan')
    pw = est.power
    fields = (
        ('power_electrical', 'electrical'),
        ('power_resistance', 'resistance'),
        ('power_inductance', 'inductance'),
        ('power_electromechanical', 'electromechanical'),
        ('power_rotor_kinetic', 'rotor_kinetic'),
        ('power_rotor_friction', 'rotor_friction'),
        ('power_spring', 'spring'),
        ('power_differential_friction', 'differential_friction'),
        ('power_joint_kinetic', 'joint_kinetic'),
        ('power_joint_friction', 'joint_friction'),
        ('power_external', 'external'),
    )
    for msg_field, attr in fields:
        setattr(msg, msg_field, nan if pw is None else float(getattr(pw, attr)))
    msg.power_unmodelled = nan if pw is None else float(pw.unmodelled)
    msg.energy_unmodelled = float(est.energy_unmodelled)
    msg.samples_fused = counters.fused % (1 << 32)
    msg.samples_rejected = counters.rejected % (1 << 32)
    msg.covariance_repairs = counters.covariance_repairs % (1 << 32)
    msg.reinitializations = counters.reinitializations % (1 << 32)
    return msg


_POWER_MSG_FIELDS = (
    'power_electrical',
    'power_resistance',
    'power_inductance',
    'power_electromechanical',
    'power_rotor_kinetic',
    'power_rotor_friction',
    'power_spring',
    'power_differential_friction',
    'power_joint_kinetic',
    'power_joint_friction',
    'power_external',
)  # fmt: skip  (the order of hyposea_ekf.POWER_FIELDS)


def fill_estimate_values(
    msg: Any,
    name: str,
    t: float,
    out: np.ndarray,
    parameters: array,
    parameter_std: array,
    counters: Counters,
) -> Any:
    """fill_estimate from a CompiledHypoSeaEkf output array (layout hyposea_ekf.O_*).

    `parameters` / `parameter_std`: the values of PHI_NAMES, as array('d'). Returns msg.
    """
    from jimi_estimator import hyposea_ekf as k

    seconds_to_stamp(t, msg.header.stamp)
    if msg.name != name:  # a refilled message keeps what does not change
        msg.name = name
        msg.filter = msg.FILTER_EKF
        msg.parameter_names = _NAMES
    msg.state = out[k.O_X : k.O_X + 4].copy()
    msg.state_covariance = out[k.O_P : k.O_P + 16].copy()
    msg.effort = out[k.O_PSI : k.O_PSI + 4].copy()
    msg.effort_variance = out[k.O_PSI_VAR : k.O_PSI_VAR + 4].copy()
    values = out.tolist()
    msg.joint_torque = values[k.O_JOINT_TORQUE]
    msg.joint_torque_variance = values[k.O_JOINT_TORQUE_VAR]
    if msg.parameters is not parameters:
        msg.parameters = parameters
    msg.parameter_std = parameter_std
    have = values[k.O_HAS_POWER] > 0.0
    nan = float('nan')
    for j, field in enumerate(_POWER_MSG_FIELDS):
        setattr(msg, field, values[k.O_POWER + j] if have else nan)
    msg.power_unmodelled = values[k.O_UNMODELLED] if have else nan
    msg.energy_unmodelled = values[k.O_ENERGY_UNMODELLED]
    msg.samples_fused = counters.fused % (1 << 32)
    msg.samples_rejected = counters.rejected % (1 << 32)
    msg.covariance_repairs = counters.covariance_repairs % (1 << 32)
    msg.reinitializations = counters.reinitializations % (1 << 32)
    return msg


def pose_from_msg(body: str, msg: Any) -> Pose:
    """geometry_msgs/PoseStamped (frame world) -> robot_state.Pose (capture-time stamp)."""
    p, o = msg.pose.position, msg.pose.orientation
    return pose_from_quaternion(
        body,
        stamp_to_seconds(msg.header.stamp),
        np.array([p.x, p.y, p.z]),
        np.array([o.x, o.y, o.z, o.w]),
    )


def joints_from_joint_state(msg: Any) -> JointSample:
    """sensor_msgs/JointState -> JointSample; names must include hip, knee."""
    names = list(msg.name)
    try:
        i_h, i_k = names.index('hip'), names.index('knee')
    except ValueError:
        raise MeasurementError(f'joint_states names {names}: need hip and knee') from None
    rates = None
    if len(msg.velocity) == len(names):
        rates = np.array([msg.velocity[i_h], msg.velocity[i_k]], dtype=float)
    return JointSample(
        stamp_to_seconds(msg.header.stamp),
        float(msg.position[i_h]),
        float(msg.position[i_k]),
        rates,
    )


def joint_efforts_from_joint_state(msg: Any) -> np.ndarray | None:
    """Measured (hip, knee) torques [N m] of a sensor_msgs/JointState, None if not given."""
    names = list(msg.name)
    if len(msg.effort) != len(names) or 'hip' not in names or 'knee' not in names:
        return None
    return np.array([msg.effort[names.index('hip')], msg.effort[names.index('knee')]], float)


def fill_joint_state(msg: Any, t: float, hip: float, knee: float) -> Any:
    """Fill a sensor_msgs/JointState with the hip and knee angles [rad] at t [s]; returns msg."""
    msg.name = ['hip', 'knee']
    msg.position = [hip, knee]
    seconds_to_stamp(t, msg.header.stamp)
    return msg


def fill_robot_state(msg: Any, est: RobotStateEstimate) -> Any:
    """Fill a jimi_msgs/RobotState from a RobotStateEstimate; returns msg."""
    seconds_to_stamp(est.t, msg.header.stamp)
    msg.header.frame_id = 'world'
    # Python floats from each array in one call (this runs at the estimator's rate)
    th_s, th_t, th_b, x_f, z_f = est.thesis_q.tolist()
    w_s, w_t, w_b, vx_f, vz_f = est.thesis_v.tolist()
    q, v = est.q.tolist(), est.v.tolist()
    msg.theta_shank, msg.theta_thigh, msg.theta_body = th_s, th_t, th_b
    msg.foot_x, msg.foot_z = x_f, z_f
    msg.theta_shank_rate, msg.theta_thigh_rate, msg.theta_body_rate = w_s, w_t, w_b
    msg.foot_x_rate, msg.foot_z_rate = vx_f, vz_f
    msg.hip_angle, msg.knee_angle = q[3], q[4]
    msg.hip_rate, msg.knee_rate = v[3], v[4]
    msg.total_mass = float(est.total_mass)
    msg.com_x, msg.com_z = est.com.tolist()
    msg.com_x_rate, msg.com_z_rate = est.com_rate.tolist()
    msg.p_cx, msg.p_cz = est.p_c.tolist()
    msg.l_c = float(est.l_c)
    msg.leg_angle, msg.leg_length = float(est.leg_angle), float(est.leg_length)
    msg.leg_angle_rate, msg.leg_length_rate = float(est.leg_angle_rate), float(est.leg_length_rate)
    msg.contact = int(est.contact)
    # torque-implied ground force in stance (0 in flight), NaN without joint torques
    msg.grf_x, msg.grf_z = est.grf.tolist()
    msg.source_body = est.source_body
    msg.pose_age = float(est.pose_age)
    msg.status_flags = int(est.status_flags)
    return msg
