"""Message <-> numpy conversions of jimi_control (the only module that knows message layouts).

Messages are duck-typed (any object with the fields works), so these functions are tested
without a ROS context; the nodes pass real jimi_msgs instances.
"""

from __future__ import annotations

import math
from typing import Any

from diagnostic_msgs.msg import DiagnosticStatus
import numpy as np
from numpy.typing import NDArray

from jimi_control.controller import ControlStatus, EstimatedState, Safety
from jimi_control.errors import StateError
from jimi_control.hyposea_torque import ActuatorMeasurement, TorqueCommand
from jimi_description.model import model_to_thesis, thesis_velocity_map
from jimi_description.params import RobotParams

SAME_SAMPLE = 1e-4  # an estimate stamped this close to the state is of that sample [s]

FloatArray = NDArray[np.float64]

JOINT_NAMES = ('hip', 'knee')


def stamp_to_seconds(stamp: Any) -> float:
    """builtin_interfaces/Time -> float seconds."""
    return float(stamp.sec) + 1e-9 * float(stamp.nanosec)


def seconds_to_stamp(t: float, stamp: Any) -> Any:
    """Fill a builtin_interfaces/Time from float seconds (t >= 0); returns it."""
    if not math.isfinite(t) or t < 0.0:
        t = 0.0
    sec = math.floor(t)
    nanosec = round((t - sec) * 1e9)
    if nanosec >= 1_000_000_000:
        sec, nanosec = sec + 1, nanosec - 1_000_000_000
    stamp.sec, stamp.nanosec = int(sec), int(nanosec)
    return stamp


def robot_state_to_estimate(msg: Any, params: RobotParams) -> EstimatedState:
    """jimi_msgs/RobotState -> EstimatedState in model coordinates (jimi_description.model).

    q from the thesis coordinates [theta_s, theta_t, theta_b, x_f, z_f] (the hip up the leg from
    the foot, as thesis_to_model), v their closed-form rates (qdot_thesis = T(q) v solved, T =
    thesis_velocity_map; scalar math at 1 kHz). Raises StateError on non-finite input.
    """
    th_s, th_t, th_b = msg.theta_shank, msg.theta_thigh, msg.theta_body
    w_s, w_t, w_b = msg.theta_shank_rate, msg.theta_thigh_rate, msg.theta_body_rate
    x_f, z_f, vx_f, vz_f = msg.foot_x, msg.foot_z, msg.foot_x_rate, msg.foot_z_rate
    if not math.isfinite(th_s + th_t + th_b + x_f + z_f + w_s + w_t + w_b + vx_f + vz_f):
        th = [th_s, th_t, th_b, x_f, z_f]
        raise StateError(f'non-finite RobotState: q = {th}, qdot = {[w_s, w_t, w_b, vx_f, vz_f]}')
    ls, lt = params.shank.length, params.thigh.length
    ss, cs, st, ct = math.sin(th_s), math.cos(th_s), math.sin(th_t), math.cos(th_t)
    q = np.array(
        [x_f - ls * ss - lt * st, z_f + ls * cs + lt * ct, th_b, th_t - th_b, th_s - th_t]
    )
    v = np.array(
        [
            vx_f - ls * cs * w_s - lt * ct * w_t,
            vz_f - ls * ss * w_s - lt * st * w_t,
            w_b,
            w_t - w_b,
            w_s - w_t,
        ]
    )
    grf = np.array([msg.grf_x, msg.grf_z], dtype=float)
    return EstimatedState(
        stamp=stamp_to_seconds(msg.header.stamp), q=q, v=v, contact=int(msg.contact), grf=grf
    )


def estimate_to_thesis(q: FloatArray, v: FloatArray, params: RobotParams) -> dict[str, float]:
    """Model (q, v) -> the RobotState coordinate fields (for tests and tools)."""
    th = model_to_thesis(q, params)
    th_dot = thesis_velocity_map(params, q) @ v
    names = ('theta_shank', 'theta_thigh', 'theta_body', 'foot_x', 'foot_z')
    out = {n: float(x) for n, x in zip(names, th, strict=True)}
    out.update({f'{n}_rate': float(x) for n, x in zip(names, th_dot, strict=True)})
    return out


def fill_torque_command(msg: Any, t: float, tau: FloatArray) -> Any:
    """jimi_msgs/JointTorqueCommand from tau [hip, knee] [N m]."""
    seconds_to_stamp(t, msg.header.stamp)
    msg.name = list(JOINT_NAMES)
    msg.torque = [float(tau[0]), float(tau[1])]
    return msg


def torque_command_to_dict(msg: Any) -> dict[str, float]:
    """JointTorqueCommand -> {name: torque}; refuses mismatched lengths or non-finite values."""
    if len(msg.name) != len(msg.torque):
        raise StateError(f'JointTorqueCommand: {len(msg.name)} names, {len(msg.torque)} torques')
    out = {str(n): float(x) for n, x in zip(msg.name, msg.torque, strict=True)}
    bad = [n for n, x in out.items() if not math.isfinite(x)]
    if bad:
        raise StateError(f'JointTorqueCommand: non-finite torque for {bad}')
    return out


STATUS_FIELDS = (
    'phase',
    'sigma',
    'hop_count',
    'apex_height',
    'apex_height_target',
    'forward_speed_target',
    'forward_speed',
    'desired_grf_x',
    'desired_grf_z',
    'estimated_grf_x',
    'estimated_grf_z',
    'desired_com_torque',
    'knee_torque',
    'hip_torque',
    'qp_solve_time',
    'qp_status',
    'qp_failures',
    'step_overruns',
    'friction_cone_violations',
    'safety_state',
    'safety_reason',
)


def fill_status(msg: Any, status: ControlStatus) -> Any:
    """jimi_msgs/ControllerStatus from a ControlStatus."""
    seconds_to_stamp(status.stamp, msg.header.stamp)
    seconds_to_stamp(status.state_stamp, msg.state_stamp)
    seconds_to_stamp(status.last_touchdown, msg.last_touchdown)
    seconds_to_stamp(status.last_liftoff, msg.last_liftoff)
    for name in STATUS_FIELDS:
        value = getattr(status, name)
        current = getattr(msg, name)
        if isinstance(current, str):
            setattr(msg, name, str(value))
        elif isinstance(current, int) and not isinstance(current, bool):
            setattr(msg, name, int(value))
        else:
            setattr(msg, name, float(value))
    return msg


def actuator_measurement(state: Any, estimate: Any | None, gear_je: float, gear_er: float):
    """ActuatorState (+ optional HypoSeaEstimate) -> ActuatorMeasurement.

    With an estimate of this very sample (its stamp is the state's), the deflection rate is
    thetadot_e = thetadot_r / G_er - G_je thetadot_j from its efforts psi = [i_m, thetadot_r,
    thetadot_j, tau_ee] (4.20-4.24, 4.31). An estimate of an earlier sample is not used: the
    torque loop answers each sample before the estimator has fused it (composed, the estimator
    runs after the fast path), and a rotor speed a few ms old is wrong by tens of rad/s when
    the voltage saturates; the board's rotor speed and the loop's own deflection rate are.
    """
    rate = math.nan
    rotor_velocity = float(state.rotor_velocity)
    stamp = stamp_to_seconds(state.header.stamp)
    if estimate is not None and abs(stamp_to_seconds(estimate.header.stamp) - stamp) < SAME_SAMPLE:
        psi = estimate.effort
        if len(psi) == 4:
            w_r, w_j = float(psi[1]), float(psi[2])
            if math.isfinite(w_r + w_j):
                rotor_velocity = w_r
                rate = w_r / gear_er - gear_je * w_j
    return ActuatorMeasurement(
        stamp=stamp,
        joint_angle=float(state.joint_angle),
        spring_deflection=float(state.spring_deflection),
        rotor_velocity=rotor_velocity,
        rotor_angle=float(state.rotor_angle),
        motor_current=float(state.motor_current),
        bus_voltage=float(state.bus_voltage),
        deflection_rate=rate,
    )


def fill_actuator_command(
    msg: Any, t: float, name: str, cmd: TorqueCommand, max_current: float, max_duty: float
) -> Any:
    """jimi_msgs/ActuatorCommand from a TorqueCommand."""
    seconds_to_stamp(t, msg.header.stamp)
    msg.name = name
    msg.mode = int(cmd.mode)
    msg.setpoint = float(cmd.setpoint)
    msg.max_current = float(max_current)
    msg.max_duty = float(max_duty)
    return msg


def controller_diagnostics(
    st: ControlStatus, steps: int, rejected_states: int, rejected_commands: int
) -> tuple[bytes, str, dict[str, Any]]:
    """(level, message, values) of the controller's DiagnosticStatus.

    OK while armed, WARN when disarmed, in e-stop or on a stale state, ERROR once fallen or
    faulted (diagnostic_msgs/DiagnosticStatus levels, bytes as rclpy has them).
    """
    if st.safety_state == Safety.ARMED:
        level = DiagnosticStatus.OK
    elif st.safety_state in (Safety.FALLEN, Safety.FAULT):
        level = DiagnosticStatus.ERROR
    else:
        level = DiagnosticStatus.WARN
    values = {
        'safety_state': st.safety_state,
        'safety_reason': st.safety_reason,
        'hop_count': st.hop_count,
        'qp_failures': st.qp_failures,
        'step_overruns': st.step_overruns,
        'steps': steps,
        'friction_cone_clips': st.friction_cone_violations,
        'rejected_states': rejected_states + st.bad_states,
        'rejected_commands': rejected_commands,
        'rocket_rise_m': f'{st.rocket_rise:.4f}',
        'qp_solve_time_s': f'{st.qp_solve_time:.6f}',
    }
    return level, st.safety_reason or 'armed', values
