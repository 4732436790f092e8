"""The lockstep gate's ROS side: what tells it the graph has answered, and what it says.

Shared by the two lockstep sources (simulator_node, board_emulator_node): each also counts its
actuators' answers itself (it reads actuators/<name>/command for its own reasons).
"""

from __future__ import annotations

from collections.abc import Callable
import time

from rclpy.node import Node

from jimi_common import qos, topics
from jimi_msgs.msg import JointTorqueCommand, RobotState  # type: ignore[attr-defined]
from jimi_sim import conversions as cv
from jimi_sim.lockstep import LockstepGate


def follow_the_graph(node: Node, gate: LockstepGate, answered: Callable[[], None]) -> None:
    """Feed `gate` the joint_torque_command and robot_state stamps it follows [s, sim time].

    `answered` runs after each (the node takes the steps the gate now allows).
    """

    def on_torque(msg: JointTorqueCommand) -> None:
        gate.on_torque_command(cv.from_time(msg.header.stamp))
        answered()

    def on_state(msg: RobotState) -> None:
        gate.on_robot_state(cv.from_time(msg.header.stamp))
        answered()

    sensor = qos.SENSOR
    if gate.follow_torque_command:
        node.create_subscription(
            JointTorqueCommand, topics.JOINT_TORQUE_COMMAND, on_torque, sensor
        )
    if gate.follow_robot_state:
        node.create_subscription(RobotState, topics.ROBOT_STATE, on_state, sensor)


def gate_ready(node: Node, gate: LockstepGate) -> bool:
    """Whether `gate` releases the next step now; a publisher it stops waiting for is logged."""
    dropouts = gate.counters.dropouts
    if not gate.ready(time.monotonic()):
        return False
    if gate.counters.dropouts > dropouts:
        node.get_logger().warning(
            f'lockstep: no answer within lockstep_timeout from '
            f'{", ".join(gate.last_dropped)}: not waited for until heard again'
        )
    return True
