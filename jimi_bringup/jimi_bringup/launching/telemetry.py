"""Telemetry: every intra-process publish of a container, in batches, for a recorder.

A recorder subscribed to each 1 kHz topic of the robot graph takes ~12 000 DDS messages a
second, and each costs its publisher ~60-120 us on the robot's computer (brief). The
container's publishers already hold every message in the process (intra_process.py): each
hands this tap its message serialized (jimi_common.cdr, a few us) and the tap sends them
together every `period` on
`<container>/telemetry` (jimi_msgs/MessageBatch, reliable), ~100 DDS messages a second. Only
while that topic has a subscriber; otherwise a publish costs the tap one attribute check.
`jimi bag record` unpacks the batches into the bag under the original topics and types.

Nothing is dropped silently: a batch beyond `max_messages` counts the rest in `dropped` (the
next batch carries the count, the recorder reports it per container).
"""

from __future__ import annotations

import threading
from typing import Any

from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

from jimi_bringup.launching import batch_cdr
from jimi_common.clock import now_nanoseconds
from jimi_common.intra_process import IntraProcessBus
from jimi_msgs.msg import MessageBatch  # type: ignore[attr-defined]

BATCH_QOS = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE)  # 2 s of batches
TELEMETRY_TYPE = 'jimi_msgs/msg/MessageBatch'


def type_name(msg_type: Any) -> str:
    """'pkg/msg/Name' of a generated message class."""
    return f'{msg_type.__module__.split(".")[0]}/msg/{msg_type.__name__}'


class Telemetry:
    """The tap of one bus: record() from any thread, flushed by a thread of its own.

    Not by an executor timer: an executor saturated by subscription events (a composed graph
    fed over DDS under load) starves its timers, and the batches would stop when they matter.
    """

    def __init__(
        self, node: Node, bus: IntraProcessBus, period: float = 0.01, max_messages: int = 5000
    ) -> None:
        """Publish on `~/telemetry` of `node` every `period` [s]."""
        self.node = node
        self.bus = bus
        self.max_messages = max_messages
        self.pub = node.create_publisher(MessageBatch, '~/telemetry', BATCH_QOS)
        self.topic_name = self.pub.topic_name
        self.active = False
        self._lock = threading.Lock()
        self._topics: dict[str, int] = {}
        self._types: list[str] = []
        self._names: list[str] = []
        self._clear()
        self.sequence = 0
        self.sent = 0  # messages sent in batches
        self.dropped_total = 0
        self._clock = node.get_clock()
        self.period = period
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name='telemetry', daemon=True)
        bus.tap = self
        self._thread.start()

    def _run(self) -> None:
        ticks = 0
        while not self._stop.wait(self.period):
            if ticks % 10 == 0:  # a new or gone subscriber is seen within 10 periods
                self._check_subscribers()
            ticks += 1
            self.flush()

    def close(self) -> None:
        """Stop the flushing thread (before the node is destroyed)."""
        self._stop.set()
        self._thread.join(timeout=2.0)

    def _clear(self) -> None:
        self._index: list[int] = []
        self._stamps: list[int] = []
        self._ends: list[int] = []
        self._chunks: list[bytes] = []
        self._size = 0
        self._dropped = 0

    def _check_subscribers(self) -> None:
        self.active = self.pub.get_subscription_count() > 0

    def record(self, topic: str, msg_type: Any, data: bytes) -> None:
        """Add one published message, serialized (CDR), to the current batch.

        Publishers call it only while `active` (a subscriber listens): serializing costs.
        """
        stamp = now_nanoseconds(self.node)
        with self._lock:
            if len(self._index) >= self.max_messages:
                self._dropped += 1
                return
            k = self._topics.get(topic)
            if k is None:
                k = self._topics[topic] = len(self._names)
                self._names.append(topic)
                self._types.append(type_name(msg_type))
            self._index.append(k)
            self._stamps.append(stamp)
            self._size += len(data)
            self._ends.append(self._size)
            self._chunks.append(data)

    def flush(self) -> None:
        """Send what was recorded since the last flush as one MessageBatch."""
        if not self.active and not self._index:
            return
        with self._lock:
            index, stamps, ends, chunks = self._index, self._stamps, self._ends, self._chunks
            dropped = self._dropped
            for topic, msg_type in self.bus.topic_types().items():  # also the silent ones
                if topic not in self._topics:
                    self._topics[topic] = len(self._names)
                    self._names.append(topic)
                    self._types.append(type_name(msg_type))
            names, types = list(self._names), list(self._types)
            self._clear()
        if not index and not dropped:
            return
        raw = batch_cdr.encode(
            self._clock.now().nanoseconds, self.sequence, dropped, names, types,
            index, stamps, ends, b''.join(chunks),
        )  # fmt: skip
        self.pub.publish(raw)  # serialized already (batch_cdr: not through the message class)
        self.sequence += 1
        self.sent += len(index)
        self.dropped_total += dropped

    def report(self) -> dict[str, Any]:
        """Counts for diagnostics."""
        return {
            'active': self.active,
            'batches': self.sequence,
            'messages_sent': self.sent,
            'messages_dropped': self.dropped_total,
        }
