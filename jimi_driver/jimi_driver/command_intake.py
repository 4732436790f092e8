"""How the driver node takes the controllers' actuator commands to its core.

One of three ways, chosen at configure:
- command_push: each command goes to its board from its subscription callback
  (DriverCore.push_command), one status period sooner than at the next STATUS;
- composed (intra-process) without push: the callback keeps the newest command of each board
  and the I/O thread takes it right before its decision (`take`);
- alone without push: the I/O thread takes the newest command itself from the subscriptions
  of a helper node no executor spins, so a 1 kHz command stream costs no executor wake-up.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
import time
from typing import Any

import rclpy
from rclpy.node import Node

from jimi_common import intra_process as ipc
from jimi_common import qos, topics
from jimi_driver import conversions as conv
from jimi_driver.driver_core import DriverCore
from jimi_hardware.safety import CommandRequest
from jimi_msgs.msg import ActuatorCommand  # type: ignore[attr-defined]


class CommandIntake:
    """The `actuators/<name>/command` subscriptions of the driver node, and `take`."""

    def __init__(
        self,
        node: Node,
        names: list[str],
        push: bool,
        core: Callable[[], DriverCore | None],
        clock: Callable[[], float],
    ) -> None:
        """Subscribe the commands of the named boards, the way `push` and composition call for.

        core: the node's core at each push (None: the command is dropped); clock: node time [s].
        """
        composed = ipc.bus_for(node.context) is not None
        self._core = core
        self._clock = clock
        self._io_node: Any = None
        self._taken: dict[str, Any] = {}  # name -> subscription the I/O thread takes from
        self._latest: dict[str, ActuatorCommand] = {}
        if not push and not composed:
            self._io_node = rclpy.create_node(
                f'{node.get_name()}_io', namespace=node.get_namespace(), context=node.context,
                start_parameter_services=False,
            )  # fmt: skip
            self._taken = {
                n: self._io_node.create_subscription(
                    ActuatorCommand, topics.actuator_command(n), lambda _msg: None, qos.COMMAND
                )
                for n in names
            }
        # command_push: each command goes to its board from this callback; composed
        # (intra-process) without push, it is kept for the next decision.
        self.subscriptions = [
            ipc.create_subscription(
                node,
                ActuatorCommand,
                topics.actuator_command(n),
                partial(self._push if push else self._keep, n),
                qos.COMMAND,
            )
            for n in names
            if push or composed
        ]

    def take(self, name: str, now: float) -> CommandRequest | None:
        """The newest command of a board since the last take (I/O thread), None if none came."""
        sub = self._taken.get(name)
        if sub is None:  # composed: the newest command handed over in-process
            latest = self._latest.pop(name, None)
        else:
            latest = None
            with sub.handle:
                while (taken := sub.handle.take_message(sub.msg_type, False)) is not None:
                    latest = taken[0]
        return None if latest is None else conv.command_request(latest, now, time.monotonic())

    def close(self) -> None:
        """Release the helper node (the subscriptions on the driver node are its to destroy)."""
        if self._io_node is not None:
            self._io_node.destroy_node()
            self._io_node = None

    def _keep(self, name: str, msg: ActuatorCommand) -> None:
        self._latest[name] = msg

    def _push(self, name: str, msg: ActuatorCommand) -> None:
        core = self._core()
        if core is not None:
            now = self._clock()
            core.push_command(name, conv.command_request(msg, now, time.monotonic()), now)
