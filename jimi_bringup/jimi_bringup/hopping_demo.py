"""The hopping run of `jimi demo`: the real controller core on the real simulator core, recorded.

The chapter-5 controller (jimi_control.CentroidalController: Pinocchio + OSQP) closes the loop
on jimi_sim's Simulator (rigid contact, root-found touch-downs, ideal joint-torque actuators)
in lockstep at 1 kHz, in this process, and every step is written to a rosbag2 MCAP bag with the
suite's message types and topic names (simulator/ground_truth/*, controller/status,
joint_torque_command), so the bag opens in `jimi bag info`, `jimi plot --dashboard`, Foxglove or
`ros2 bag`. Lockstep (no DDS) because the 1 kHz loop over DDS is not yet reliable on a 2-core
machine (docs/CONTROL.md); the DDS graph part of the demo is separate.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from pathlib import Path
import time

from rclpy.serialization import serialize_message
from rosbags.rosbag2 import StoragePlugin, Writer

from jimi_bringup.bag.typestore import workspace_typestore
from jimi_control.controller import CentroidalController, Safety
from jimi_control.conversions import fill_status, fill_torque_command
from jimi_control.gains import offline_gains
from jimi_description.params import load_robot
from jimi_msgs.msg import ControllerStatus, JointTorqueCommand  # type: ignore[attr-defined]
from jimi_sim.conversions import contact_event, energy, robot_state
from jimi_sim.sim_plant import JimiSimPlant

CONTROL_DT = 1e-3  # [s]
TRUTH_TOPIC = '/simulator/ground_truth/robot_state'
TOPICS = {
    TRUTH_TOPIC: 'jimi_msgs/msg/RobotState',
    '/simulator/ground_truth/energy': 'jimi_msgs/msg/SimEnergy',
    '/simulator/ground_truth/contact_events': 'jimi_msgs/msg/ContactEvent',
    '/controller/status': 'jimi_msgs/msg/ControllerStatus',
    '/joint_torque_command': 'jimi_msgs/msg/JointTorqueCommand',
}


@dataclass
class HopRunResult:
    """What the hopping run did (the figures of summary.json)."""

    bag: Path
    sim_time: float = 0.0  # simulated [s]
    wall_time: float = 0.0  # [s]
    hops: int = 0
    fallen: bool = False
    fall_reason: str = ''
    apex_heights: list[float] = field(default_factory=list)  # CoM rise per hop [m]
    mean_speed_in_place: float = math.nan  # CoM x speed while hopping in place [m/s]
    mean_speed_forward: float = math.nan  # CoM x speed in the forward part [m/s]
    cone_violations: int = 0  # simulator's friction-cone check, whole run
    qp_failures: int = 0
    control_steps: int = 0
    messages: dict[str, int] = field(default_factory=dict)

    @property
    def control_rate(self) -> float:
        """Control steps per wall second [Hz] (lockstep: as fast as the machine goes)."""
        return self.control_steps / self.wall_time if self.wall_time > 0 else math.nan


def run_hopping(
    bag: Path,
    robot_name: str = 'design',
    in_place_s: float = 6.0,
    forward_s: float = 6.0,
    forward_speed: float = 0.5,
    record_every: int = 2,
) -> HopRunResult:
    """Hop in place, then forward at `forward_speed` [m/s]; write every `record_every` step."""
    if bag.exists():
        raise FileExistsError(f'bag folder exists: {bag}')
    robot = load_robot(robot_name)
    plant = JimiSimPlant(robot)  # ideal actuators, dropped from 0.2 m
    ctrl = CentroidalController(robot, offline_gains())
    ctrl.arm(True)
    store = workspace_typestore()
    writer = Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    conns = {t: writer.add_connection(t, ty, typestore=store) for t, ty in TOPICS.items()}
    result = HopRunResult(bag=bag, messages=dict.fromkeys(TOPICS, 0))

    def write(topic: str, t: float, msg: object) -> None:
        writer.write(conns[topic], round(t * 1e9), serialize_message(msg))
        result.messages[topic] += 1

    duration = in_place_s + forward_s
    x_marks: dict[str, tuple[float, float]] = {}
    events_seen = 0
    status_msg, torque_msg = ControllerStatus(), JointTorqueCommand()
    start = time.perf_counter()
    try:
        for k in range(round(duration / CONTROL_DT)):
            t = plant.t
            ramp = min(max(t - in_place_s, 0.0) / 2.0, 1.0)
            ctrl.set_speed_target(forward_speed * ramp)
            tau, status = ctrl.step(t, plant.state())
            if status.safety_state != Safety.ARMED:
                result.fallen, result.fall_reason = True, status.safety_reason
                break
            plant.apply(tau, CONTROL_DT)
            result.control_steps += 1
            if status.hop_count > len(result.apex_heights):
                result.apex_heights.append(status.apex_height)
            com_x = float(plant.com()[0])
            for mark, at in (('a', 2.0), ('b', in_place_s), ('c', in_place_s + 3.0)):
                if mark not in x_marks and t >= at:
                    x_marks[mark] = (t, com_x)
            sim = plant.sim
            for event in sim.events[events_seen:]:
                write('/simulator/ground_truth/contact_events', event.t, contact_event(event))
            events_seen = sim.event_count
            if k % record_every == 0:
                write(TRUTH_TOPIC, sim.t, robot_state(sim.robot_state(), sim.t))
                write('/controller/status', t, fill_status(status_msg, status))
                write('/joint_torque_command', t, fill_torque_command(torque_msg, t, tau))
            if k % 10 == 0:
                write(
                    '/simulator/ground_truth/energy',
                    sim.t,
                    energy(sim.energies(), sim.powers(), sim.t),
                )
    finally:
        writer.close()
    result.wall_time = time.perf_counter() - start
    result.sim_time = plant.t
    result.hops = status.hop_count
    result.cone_violations = plant.cone_violations()
    result.qp_failures = status.qp_failures
    x_marks['end'] = (plant.t, float(plant.com()[0]))
    x_marks.setdefault('b', x_marks['end'])  # no forward part: in place until the end
    if 'a' in x_marks and 'b' in x_marks:
        (ta, xa), (tb, xb) = x_marks['a'], x_marks['b']
        result.mean_speed_in_place = (xb - xa) / (tb - ta)
    if 'c' in x_marks and not result.fallen:
        (tc, xc), (te, xe) = x_marks['c'], x_marks['end']
        result.mean_speed_forward = (xe - xc) / (te - tc) if te > tc else math.nan
    return result
