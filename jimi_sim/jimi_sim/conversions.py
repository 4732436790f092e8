"""Message <-> core conversions of jimi_sim (the only module that touches both).

Stamps are sim time [s] (the simulator is the /clock source). Units follow the messages.
"""

from __future__ import annotations

from collections.abc import Mapping
import math
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from jimi_common.stamps import from_time, to_time  # noqa: F401 (re-exported for lockstep_topics)
from jimi_hardware.safety import CommandRequest
from jimi_hardware.vicon_frames import quaternion_xyzw
from jimi_msgs.msg import ActuatorCommand, ActuatorState, ContactEvent, RobotState, SimEnergy  # type: ignore[attr-defined]
from jimi_sim.physics.board import BoardOutput
from jimi_sim.physics.sensors import StatusReading, ViconReading
from jimi_sim.physics.types import ContactEvent as CoreEvent
from jimi_sim.physics.types import Energies, Powers, RobotStateData
from jimi_sim.runner import SimRunner, StepOutput

BOARD_IDS = {'hip': 1, 'knee': 2}
"""Board id reported per actuator (the same as the emulated boards)."""


def clock(t: float) -> Clock:
    """/clock message of sim time t [s]."""
    return Clock(clock=to_time(t))


def command_request(msg: ActuatorCommand, received: float) -> CommandRequest:
    """CommandRequest of an ActuatorCommand received at sim time `received` [s]."""
    return CommandRequest(
        mode=int(msg.mode),
        setpoint=float(msg.setpoint),
        max_current=float(msg.max_current),
        max_duty=float(msg.max_duty),
        max_voltage=float(msg.max_voltage),
        received=received,
    )


def actuator_state(r: StatusReading, board: BoardOutput | None, armed: bool) -> ActuatorState:
    """ActuatorState of a status reading (what the driver would publish for that packet)."""
    msg = ActuatorState()
    msg.header.stamp = to_time(r.stamp)
    msg.name = r.name
    msg.board_id = BOARD_IDS.get(r.name, 0)
    msg.sequence = r.sequence % (1 << 32)
    msg.board_time = r.stamp
    msg.rotor_angle = r.rotor_angle
    msg.rotor_velocity = r.rotor_velocity
    msg.spring_deflection = r.spring_deflection
    msg.joint_angle = r.joint_angle
    msg.spring_torque = r.spring_torque
    msg.motor_current = r.motor_current
    msg.bus_voltage = r.bus_voltage
    msg.applied_duty = r.applied_duty
    msg.applied_voltage = r.applied_voltage
    msg.mode = board.mode if board is not None else 0
    msg.armed = armed
    msg.calibrated = True
    msg.fault_flags = board.faults if board is not None else 0
    return msg


def joint_state(readings: Mapping[str, StatusReading]) -> JointState:
    """JointState (hip, knee order of the mapping): theta_j [rad], rate [rad/s], G_je tau_ee."""
    msg = JointState()
    msg.header.stamp = to_time(min(r.stamp for r in readings.values()))
    msg.name = list(readings)
    msg.position = [r.joint_angle for r in readings.values()]
    msg.velocity = [r.joint_velocity for r in readings.values()]
    msg.effort = [r.joint_torque for r in readings.values()]
    return msg


def pose(reading: ViconReading) -> PoseStamped:
    """PoseStamped in 'world' of a Vicon reading, stamped with its capture time."""
    msg = PoseStamped()
    msg.header.stamp = to_time(reading.capture_time)
    msg.header.frame_id = 'world'
    p = reading.position
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(c) for c in p)
    x, y, z, w = quaternion_xyzw(reading.rotation)
    o = msg.pose.orientation
    o.x, o.y, o.z, o.w = x, y, z, w
    return msg


def robot_state(s: RobotStateData, t: float) -> RobotState:
    """RobotState of ground truth (status STATUS_GROUND_TRUTH)."""
    msg = RobotState()
    msg.header.stamp = to_time(t)
    msg.header.frame_id = 'world'
    for name in RobotStateData.__dataclass_fields__:
        setattr(msg, name, getattr(s, name))
    msg.source_body = ''
    msg.pose_age = 0.0
    msg.status_flags = RobotState.STATUS_GROUND_TRUTH
    return msg


def energy(e: Energies, p: Powers, t: float) -> SimEnergy:
    """SimEnergy of the energies and powers now."""
    msg = SimEnergy()
    msg.header.stamp = to_time(t)
    for name in Energies.__dataclass_fields__:
        setattr(msg, name, float(getattr(e, name)))
    msg.total = e.total
    msg.balance = e.balance
    msg.power_input = p.input
    msg.power_dissipation = p.dissipation
    msg.power_contact = p.contact
    msg.power_external = p.external
    msg.power_joint_hip = p.joint_hip
    msg.power_joint_knee = p.joint_knee
    return msg


def contact_event(e: CoreEvent) -> ContactEvent:
    """ContactEvent message of a core event."""
    msg = ContactEvent()
    msg.header.stamp = to_time(e.t)
    msg.header.frame_id = 'world'
    msg.kind = int(e.kind)
    msg.kind_name = e.kind.name
    msg.foot_x, msg.foot_z = float(e.foot_x), float(e.foot_z)
    msg.impulse_x, msg.impulse_z = float(e.impulse_x), float(e.impulse_z)
    msg.energy_loss = float(e.energy_loss)
    msg.friction_ratio = float(e.friction_ratio) if math.isfinite(e.friction_ratio) else 1e9
    msg.detail = e.detail
    return msg


def diagnostics(
    runner: SimRunner, faults: int, last_fault: str, extra: Mapping[str, Any] | None = None
) -> DiagnosticArray:
    """One DiagnosticStatus 'simulator' with the runner's counters (level from faults)."""
    r, c = runner, runner.counters
    st = DiagnosticStatus(name='simulator', hardware_id='jimi_sim')
    if faults:
        st.level = DiagnosticStatus.ERROR
    elif c.rejected_commands:
        st.level = DiagnosticStatus.WARN
    else:
        st.level = DiagnosticStatus.OK
    st.message = last_fault or c.last_rejection or ('paused' if r.paused else 'running')
    violations, ratio = r.sim.friction_report
    values = {
        'sim_time': f'{r.sim.t:.3f}',
        'steps': c.steps,
        'commands': c.commands,
        'rejected_commands': c.rejected_commands,
        'faults': faults,
        'events': r.sim.event_count,
        'friction_violation_steps': violations,
        'max_friction_ratio': f'{ratio:.3f}',
        'lost_status': r.sensors.lost_status,
        'lost_vicon': r.sensors.lost_vicon,
        'bus_voltage': f'{r.sim.bus_voltage:.2f}',
        'armed': all(b.safety.armed for b in r.boards.values()),
        'fallen': r.sim.fallen,
        'zeno_steps': r.sim.zeno_steps,
        **(extra or {}),
    }
    st.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
    msg = DiagnosticArray(status=[st])
    msg.header.stamp = to_time(r.sim.t)
    return msg


def step_messages(
    out: StepOutput, runner: SimRunner, truth_due: bool, energy_due: bool
) -> list[tuple[str, Any]]:
    """The messages of one step, keyed by topic.

    Keys: 'clock', 'state/<name>', 'joint_states', 'pose/<body>', 'event', 'truth', 'energy';
    occluded Vicon bodies are not published (the bridge sees no pose, as with Tracker).
    """
    armed = all(b.safety.armed for b in runner.boards.values())
    msgs: list[tuple[str, Any]] = [('clock', clock(out.t))]
    for name, reading in out.status.items():
        msgs.append((f'state/{name}', actuator_state(reading, out.board.get(name), armed)))
    if out.status and len(out.status) == len(runner.boards):
        msgs.append(('joint_states', joint_state(out.status)))
    msgs += [(f'pose/{p.body}', pose(p)) for p in out.vicon if not p.occluded]
    msgs += [('event', contact_event(e)) for e in out.events]
    sim = runner.sim
    if truth_due:
        msgs.append(('truth', robot_state(sim.robot_state(), out.t)))
    if energy_due:
        msgs.append(('energy', energy(sim.energies(), sim.powers(), out.t)))
    return msgs
