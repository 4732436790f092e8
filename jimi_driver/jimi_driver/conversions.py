"""Message <-> core conversions of jimi_driver, in one place (its nodes and their parts).

ActuatorState / JointState from `BoardSample`, `CommandRequest` from ActuatorCommand,
DiagnosticArray from `BoardReport`s, the Calibrate / CheckDirections responses from the
core's results, PoseStamped from `vicon_core.BodyPose` (stamps with jimi_common.stamps).
Units follow the messages' comments (SI).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
import math
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import JointState

from jimi_common.stamps import set_stamp, to_time
from jimi_driver.direction_check import DirectionReport
from jimi_driver.driver_core import BoardReport, BoardSample, DiagnosticLevel
from jimi_driver.limit_sweep import SweepResult
from jimi_driver.vicon_core import BodyPose, ViconReport
from jimi_hardware.board_config import Calibration
from jimi_hardware.safety import CommandRequest
from jimi_msgs.msg import ActuatorCommand, ActuatorState  # type: ignore[attr-defined]


def fill_actuator_state(msg: ActuatorState, sample: BoardSample) -> ActuatorState:
    """Write one status sample into `msg` (reused at 1 kHz: a new message costs ~30 us)."""
    set_stamp(msg.header.stamp, sample.stamp)
    msg.name = sample.name
    msg.board_id = sample.board_id
    msg.sequence = sample.sequence
    msg.board_time = sample.board_time
    msg.rotor_angle = sample.rotor_angle
    msg.rotor_velocity = sample.rotor_velocity
    msg.spring_deflection = sample.spring_deflection
    msg.joint_angle = sample.joint_angle
    msg.spring_torque = sample.spring_torque
    msg.motor_current = sample.motor_current
    msg.bus_voltage = sample.bus_voltage
    msg.applied_duty = sample.applied_duty
    msg.applied_voltage = sample.applied_voltage
    msg.mode = int(sample.mode)
    msg.armed = sample.armed
    msg.calibrated = sample.calibrated
    msg.fault_flags = int(sample.fault_flags)
    return msg


def actuator_state(sample: BoardSample) -> ActuatorState:
    """A new ActuatorState of one status sample (header.frame_id empty: joint space)."""
    return fill_actuator_state(ActuatorState(), sample)


def fill_joint_state(msg: JointState, samples: Sequence[BoardSample]) -> JointState:
    """JointState of the latest sample of every board; stamp = the oldest sample's stamp.

    position theta_j [rad], velocity [rad/s] (NaN until two samples), effort
    G_je tau_ee [N m] (4.19; NaN when uncalibrated).
    """
    set_stamp(msg.header.stamp, min(s.stamp for s in samples))
    msg.name = [s.name for s in samples]
    msg.position = [s.joint_angle for s in samples]
    msg.velocity = [s.joint_velocity for s in samples]
    msg.effort = [s.joint_torque for s in samples]
    return msg


def joint_state(samples: Sequence[BoardSample]) -> JointState:
    """A new JointState (see fill_joint_state)."""
    return fill_joint_state(JointState(), samples)


def command_request(
    msg: ActuatorCommand, received: float, received_wall: float = math.nan
) -> CommandRequest:
    """CommandRequest from an ActuatorCommand received at node time / monotonic time [s]."""
    return CommandRequest(
        mode=int(msg.mode),
        setpoint=float(msg.setpoint),
        max_current=float(msg.max_current),
        max_duty=float(msg.max_duty),
        max_voltage=float(msg.max_voltage),
        received=received,
        received_wall=received_wall,
        status_sequence=int(msg.status_sequence),
    )


_LEVELS: dict[int, int] = {
    DiagnosticLevel.OK: DiagnosticStatus.OK,
    DiagnosticLevel.WARN: DiagnosticStatus.WARN,
    DiagnosticLevel.ERROR: DiagnosticStatus.ERROR,
}


def diagnostic_status(
    prefix: str, name: str, hardware_id: str, level: int, message: str, values: dict[str, str]
) -> DiagnosticStatus:
    """One DiagnosticStatus named '<prefix>: <name>'."""
    status = DiagnosticStatus()
    status.level = _LEVELS.get(level, DiagnosticStatus.ERROR)
    status.name = f'{prefix}: {name}'
    status.hardware_id = hardware_id
    status.message = message
    status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
    return status


def diagnostics(prefix: str, reports: Iterable[BoardReport], stamp: float) -> DiagnosticArray:
    """DiagnosticArray with one status per board report."""
    msg = DiagnosticArray()
    msg.header.stamp = to_time(stamp)
    msg.status = [
        diagnostic_status(
            prefix,
            r.name,
            f'board {r.board_id} @ {r.address}' if r.address else f'board {r.board_id}',
            r.level,
            r.message,
            r.values,
        )
        for r in reports
    ]
    return msg


def refused(response: Any, message: str) -> Any:
    """A service response that reports failure (success false, the reason in message)."""
    response.success, response.message = False, message
    return response


def fill_calibrate_response(
    response: Any, names: list[str], results: dict[str, Calibration]
) -> Any:
    """jimi_msgs/Calibrate response: the boards calibrated and their offsets [rad]."""
    response.success, response.message = True, f'calibrated {names}'
    response.spring_zero_offsets = [results[n].spring_zero for n in names]
    response.joint_offsets = [results[n].joint_offset for n in names]
    return response


def fill_check_directions_response(response: Any, reports: dict[str, DirectionReport]) -> Any:
    """jimi_msgs/CheckDirections response; per board 1 right, 0 wrong, -1 undecided."""

    def code(value: bool | None) -> int:
        return -1 if value is None else int(value)

    response.checked = list(reports)
    response.rotor_ok = [code(r.rotor_ok) for r in reports.values()]
    response.hypo_ok = [code(r.hypo_ok) for r in reports.values()]
    response.success = all(r.ok for r in reports.values())
    response.message = '\n'.join(f'{n}: {r.message}' for n, r in reports.items())
    return response


def fill_sweep_limits_response(response: Any, results: dict[str, SweepResult]) -> Any:
    """jimi_msgs/SweepLimits response: the stops and ranges per swept board [rad]."""
    response.swept = list(results)
    response.stop_min = [r.stop_min for r in results.values()]
    response.stop_max = [r.stop_max for r in results.values()]
    response.joint_min = [r.joint_min for r in results.values()]
    response.joint_max = [r.joint_max for r in results.values()]
    response.reference_error = [r.reference_error for r in results.values()]
    response.success = True
    response.message = '\n'.join(
        f'{n}: stops [{r.stop_min:.4f}, {r.stop_max:.4f}] rad, joint_min {r.joint_min:.4f}, '
        f'joint_max {r.joint_max:.4f}; calibration-side stop {r.reference_error:+.4f} rad from '
        'reference_angle'
        for n, r in results.items()
    )
    return response


def pose_stamped(pose: BodyPose, frame_id: str, msg: PoseStamped | None = None) -> PoseStamped:
    """PoseStamped of a body in the robot frame: position [m], orientation quaternion.

    Fills `msg` when given (the bridge refills one per body at 500 Hz).
    """
    msg = PoseStamped() if msg is None else msg
    set_stamp(msg.header.stamp, pose.stamp)
    msg.header.frame_id = frame_id
    p = msg.pose.position
    p.x, p.y, p.z = (float(v) for v in pose.position)
    q = msg.pose.orientation
    q.x, q.y, q.z, q.w = (float(v) for v in pose.quaternion_xyzw)
    return msg


def vicon_diagnostics(
    prefix: str, reports: Iterable[ViconReport], stamp: float
) -> DiagnosticArray:
    """DiagnosticArray of the Vicon bridge (one status per body + the stream)."""
    msg = DiagnosticArray()
    msg.header.stamp = to_time(stamp)
    msg.status = [
        diagnostic_status(prefix, r.name, 'vicon', r.level, r.message, r.values) for r in reports
    ]
    return msg


def tf_message(pose: PoseStamped, child_frame_id: str) -> Any:
    """tf2_msgs/TFMessage with one transform header.frame_id -> child (needs tf2_msgs)."""
    from geometry_msgs.msg import TransformStamped
    from tf2_msgs.msg import TFMessage

    transform = TransformStamped()
    transform.header = pose.header
    transform.child_frame_id = child_frame_id
    t = transform.transform.translation
    t.x, t.y, t.z = pose.pose.position.x, pose.pose.position.y, pose.pose.position.z
    transform.transform.rotation = pose.pose.orientation
    return TFMessage(transforms=[transform])
