"""rclpy helpers of the CLI: a short-lived node in its own context, graph queries, QoS.

QoS choice follows rosbag2's adaptive rule: subscribe best-effort if any publisher of the topic
is best-effort (a reliable subscription would not match it), transient-local if every
publisher is transient-local (so latched topics such as ``estop`` are received), and otherwise
reliable / volatile.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
import threading
import time

import rclpy
from rclpy.context import Context
from rclpy.node import Node
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)
from rclpy.signals import SignalHandlerOptions

from jimi_bringup.cli.ament import close_matches
from jimi_bringup.cli.errors import CliError, UnknownTopicError
from jimi_common.executor import make_executor

QOS_CHOICES = ('auto', 'sensor', 'reliable', 'latched')


class CliNode:
    """A node in a private context, spun by a background executor thread.

    ``signals=False`` leaves SIGINT/SIGTERM to the caller (the recorder installs its own
    handlers so that Ctrl-C closes the bag cleanly). ``executor='events'`` spins it on rclpy's
    EventsExecutor (jimi_common.executor) instead of the SingleThreadedExecutor: a
    fraction of the CPU per callback, but it never delivers QoS events (message lost,
    incompatible QoS), so a node that needs them polls them (the recorder does).
    """

    def __init__(
        self,
        name: str,
        *,
        signals: bool = False,
        args: list[str] | None = None,
        executor: str = 'single',
    ):
        self.context = Context()
        rclpy.init(
            args=args,
            context=self.context,
            signal_handler_options=SignalHandlerOptions.ALL
            if signals
            else SignalHandlerOptions.NO,
        )
        self.node = Node(name, context=self.context, start_parameter_services=False)
        self.executor = make_executor(executor, context=self.context)
        self.executor.add_node(self.node)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, name=f'{name}-spin', daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while not self._stop.is_set() and self.context.ok():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except rclpy.executors.ExternalShutdownException:
                return
            except rclpy.executors.ShutdownException:
                return

    def close(self) -> None:
        """Stop spinning, destroy the node, shut the context down (idempotent).

        The spin thread ends first: a context shut down under a spin_once in progress makes
        its next wait set fail (RCLError) in that thread.
        """
        self._stop.set()
        self._thread.join(timeout=5.0)
        if self.context.ok():
            self.context.try_shutdown()
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()


@contextmanager
def cli_node(name: str, *, signals: bool = False) -> Iterator[Node]:
    """A spinning node in a private context, closed on exit."""
    holder = CliNode(name, signals=signals)
    try:
        yield holder.node
    finally:
        holder.close()


def absolute(topic: str) -> str:
    """Relative topic names resolve in the root namespace, like ``ros2 topic`` does."""
    topic = topic.strip()
    if not topic:
        raise CliError('empty topic name')
    return topic if topic.startswith('/') else f'/{topic}'


def topic_types(node: Node) -> dict[str, list[str]]:
    """Map topic -> its types, as the graph currently knows them."""
    return dict(node.get_topic_names_and_types())


def wait_for_topic(node: Node, topic: str, timeout: float) -> str:
    """Wait up to ``timeout`` s (wall) for ``topic`` to be published; return its type name.

    UnknownTopicError (naming close matches among the known topics) if it does not appear.
    """
    topic = absolute(topic)
    deadline = time.monotonic() + timeout
    while True:
        known = topic_types(node)
        types = known.get(topic)
        if types and node.count_publishers(topic) > 0:
            return types[0]
        if time.monotonic() >= deadline:
            msg = (
                f'topic {topic!r} did not appear within {timeout:g} s'
                f'{close_matches(topic, sorted(known))}'
            )
            raise UnknownTopicError(msg)
        time.sleep(0.05)


def qos_for(node: Node, topic: str, choice: str = 'auto', depth: int = 10) -> QoSProfile:
    """The subscription QoS for ``topic``: 'auto' adapts to its publishers (see module doc)."""
    if choice == 'sensor':
        return QoSProfile(
            history=HistoryPolicy.KEEP_LAST,
            depth=max(depth, qos_profile_sensor_data.depth),
            reliability=ReliabilityPolicy.BEST_EFFORT,
            durability=DurabilityPolicy.VOLATILE,
        )
    if choice == 'reliable':
        return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth)
    if choice == 'latched':
        return QoSProfile(
            history=HistoryPolicy.KEEP_LAST,
            depth=depth,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,
        )
    if choice != 'auto':
        raise CliError(f'--qos {choice!r} is not one of {", ".join(QOS_CHOICES)}')
    infos = node.get_publishers_info_by_topic(absolute(topic))
    profiles = [info.qos_profile for info in infos]
    best_effort = any(p.reliability == ReliabilityPolicy.BEST_EFFORT for p in profiles)
    latched = bool(profiles) and all(
        p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in profiles
    )
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.BEST_EFFORT if best_effort else ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )
