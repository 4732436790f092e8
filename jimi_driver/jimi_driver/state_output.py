"""The driver node's state topics: actuators/<name>/state per sample, joint_states per round.

Called on the I/O thread for every sample. Each message is refilled, not built anew (a new
message costs ~30 us at 2 kHz; in-process readers use it within their callback). joint_states
goes out once every board has a sample newer than the last one sent, in the boards' order.
"""

from __future__ import annotations

from typing import Any

from rclpy.node import Node
from sensor_msgs.msg import JointState

from jimi_common import intra_process as ipc
from jimi_common import qos, topics
from jimi_driver import conversions as conv
from jimi_driver.board_link import BoardSample
from jimi_msgs.msg import ActuatorState  # type: ignore[attr-defined]


class StateOutput:
    """The state publishers of the driver node and the reused messages."""

    def __init__(self, node: Node, names: list[str]) -> None:
        """One ActuatorState publisher per board, and the joint_states publisher."""
        self._msgs = {n: ActuatorState() for n in names}
        self._joint_msg = JointState()
        self._pubs = {
            n: ipc.create_publisher(node, ActuatorState, topics.actuator_state(n), qos.SENSOR)
            for n in names
        }
        self._joints_pub = ipc.create_publisher(node, JointState, topics.JOINT_STATES, qos.SENSOR)
        self._fresh: dict[str, BoardSample] = {}
        self.publishers: list[Any] = [*self._pubs.values(), self._joints_pub]

    def publish(self, sample: BoardSample) -> None:
        """Publish one board's sample; joint_states when every board has a fresh one."""
        msg = conv.fill_actuator_state(self._msgs[sample.name], sample)
        self._pubs[sample.name].publish(msg)
        self._fresh[sample.name] = sample
        if len(self._fresh) == len(self._pubs):
            ordered = [self._fresh[n] for n in self._pubs]
            self._joints_pub.publish(conv.fill_joint_state(self._joint_msg, ordered))
            self._fresh = {}
