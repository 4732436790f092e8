"""Where the simulator node publishes each of `conversions.step_messages`' keys."""

from __future__ import annotations

from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState

from jimi_common import qos, topics
from jimi_description.params import ACTUATOR_NAMES
from jimi_msgs.msg import (  # type: ignore[attr-defined]
    ActuatorState,
    ContactEvent,
    RobotState,
    SimEnergy,
)
from jimi_sim.physics.sensors import VICON_BODIES


def step_publishers(node: Node, ground_truth_state: bool) -> dict[str, list[Any]]:
    """The publishers of each message key; ground_truth_state: truth on robot_state too.

    Sensor streams (actuator states, joint_states, poses, the truth-as-estimate) use the
    SENSOR profile of the driver and bridge they stand in for; truth, energy, events,
    /clock and diagnostics are RELIABLE (recorded and asserted on, none may be lost).
    """
    pub = node.create_publisher
    truth = [pub(RobotState, topics.TRUTH_STATE, qos.RELIABLE)]
    if ground_truth_state:
        truth.append(pub(RobotState, topics.ROBOT_STATE, qos.SENSOR))
    out: dict[str, list[Any]] = {
        'clock': [pub(ClockMsg, topics.CLOCK, qos.RELIABLE)],
        'joint_states': [pub(JointState, topics.JOINT_STATES, qos.SENSOR)],
        'truth': truth,
        'energy': [pub(SimEnergy, topics.TRUTH_ENERGY, qos.RELIABLE)],
        'event': [pub(ContactEvent, topics.TRUTH_EVENTS, qos.RELIABLE)],
        'diagnostics': [pub(DiagnosticArray, topics.DIAGNOSTICS, qos.RELIABLE)],
    }
    for n in ACTUATOR_NAMES:
        out[f'state/{n}'] = [pub(ActuatorState, topics.actuator_state(n), qos.SENSOR)]
    for b in VICON_BODIES:
        out[f'pose/{b}'] = [pub(PoseStamped, topics.vicon_pose(b), qos.SENSOR)]
    return out
