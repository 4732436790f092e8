"""The driver node's e-stop subscription, on a node, executor and thread of its own.

It acts even while a service callback (a calibration, seconds long) holds the driver node's
executor: an e-stop must reach the boards whatever the node is doing.
"""

from __future__ import annotations

from collections.abc import Callable
import threading

import rclpy
from rclpy.node import Node
from std_msgs.msg import Bool

from jimi_common import qos, topics
from jimi_common.executor import make_executor, spin_executor


class EstopListener:
    """`estop` (std_msgs/Bool, latched) -> `on_estop`, from a thread named 'estop'."""

    def __init__(self, owner: Node, on_estop: Callable[[Bool], None]) -> None:
        """Subscribe on `<owner>_estop` (the owner's namespace and context); start spinning."""
        self._node = rclpy.create_node(
            f'{owner.get_name()}_estop', namespace=owner.get_namespace(), context=owner.context,
            start_parameter_services=False,
        )  # fmt: skip
        self._node.create_subscription(Bool, topics.ESTOP, on_estop, qos.LATCHED)
        self._executor = make_executor('single', context=owner.context)
        self._executor.add_node(self._node)
        self._stop = threading.Event()
        self._thread = threading.Thread(
            target=spin_executor,
            args=(self._executor, owner.context, self._stop),
            name='estop',
            daemon=True,
        )
        self._thread.start()

    def stop(self) -> None:
        """Stop the thread, then release the executor and the node."""
        self._stop.set()
        self._thread.join(timeout=2.0)
        self._executor.shutdown()
        self._node.destroy_node()
