"""``BagRecorder``: record live topics into a rosbag2 bag (version 9, MCAP storage).

Raw (serialized CDR) subscriptions are written as received, with the message definitions
embedded (MCAP schemas) from the workspace type store. The recorder re-scans the graph every
``rescan_period`` s, so topics that appear after recording started are recorded too (for
``-a`` / a profile / named topics that are not up yet). Each subscription adapts its QoS to the
publishers (best-effort if any publisher is, e.g. the 1 kHz sensor-data streams). Timestamps are
the receive time on the recorder node's clock [ns] (system time; sim time with use_sim_time).

Lost messages the recorder can know about are counted per topic: the middleware's
``message_lost`` events (e.g. best-effort samples dropped) and QoS-incompatible publishers,
taken every ``rescan_period`` and once more at stop (bag/qos_events.py: the recorder spins on
rclpy's EventsExecutor, which does not deliver QoS events).
Telemetry batches: a composition container (jimi_bringup/launching/telemetry.py) sends every
message its nodes publish in-process as jimi_msgs/MessageBatch on ``<container>/telemetry``.
The recorder subscribes to such topics (reliable) and writes each message of a batch under
its own topic and type, with its publish time, instead of subscribing to those topics one by
one (~12 000 DDS messages a second for the robot graph against ~100 batches). Topics a batch
names are not subscribed individually; while a telemetry topic's first batch is awaited (at
most ``BATCH_WAIT`` s) no other topic is subscribed, so none is recorded twice. Batches lost
between the processes (sequence gaps) and messages the container could not batch count as
lost on the telemetry topic's row.

Usable as a library (``start()`` / ``stop()`` or ``with BagRecorder(...)``) and by
``jimi bag record``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
import os
from pathlib import Path
import threading
import time
from typing import Any

from rclpy.clock import Clock, ClockType
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_policy_name_from_kind
from rosbags.rosbag2 import StoragePlugin, Writer, WriterError
from rosbags.typesys import TypesysError
import yaml

from jimi_bringup.bag.profiles import RecordProfile
from jimi_bringup.bag.qos import qos_to_bag
from jimi_bringup.bag.qos_events import PolledSubscriptionEvents
from jimi_bringup.bag.typestore import ensure_type, workspace_typestore
from jimi_bringup.cli.conversions import resolve_type
from jimi_bringup.cli.errors import CliError, OutputExistsError, UnknownTypeError
from jimi_bringup.cli.graph import CliNode, absolute, qos_for
from jimi_bringup.launching import batch_cdr
from jimi_common import heap
from jimi_common.executor import executor_kind

BATCH_TYPE = 'jimi_msgs/msg/MessageBatch'
BATCH_WAIT = 2.0  # longest wait for a telemetry topic's first batch [s]
BATCH_QOS = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE)


@dataclass
class TopicRecord:
    """What happened to one recorded topic."""

    topic: str
    msgtype: str
    qos: str  # 'reliable' / 'best_effort' (+ ' transient_local')
    written: int = 0  # messages written to the bag
    lost: int = 0  # messages the middleware reported lost (message_lost events)
    incompatible_qos: int = 0  # publishers that could not be matched (QoS incompatible)
    not_written: int = 0  # received but not written because the bag failed (see failure)
    batches: int = 0  # telemetry batches received (a container's MessageBatch topic)


@dataclass
class RecordSummary:
    """The result of a recording: per-topic counts, skipped / missing topics, duration."""

    path: Path
    topics: dict[str, TopicRecord] = field(default_factory=dict)
    skipped: dict[str, str] = field(default_factory=dict)  # topic -> reason not recorded
    missing: list[str] = field(default_factory=list)  # requested topics that never appeared
    duration: float = 0.0  # wall time recorded [s]
    failure: str = ''  # why the bag could not be written completely ('' = it was)

    @property
    def written(self) -> int:
        """Messages written, all topics."""
        return sum(t.written for t in self.topics.values())

    @property
    def lost(self) -> int:
        """Messages known lost, all topics."""
        return sum(t.lost for t in self.topics.values())

    def format(self) -> str:
        """A table like the one ``jimi bag record`` prints at the end."""
        lines = [f'bag: {self.path}  ({self.duration:.1f} s recorded)']
        width = max([len(t) for t in self.topics] + [5])
        lines.append(f'  {"topic":<{width}}  {"written":>8}  {"lost":>6}  type / qos')
        for name in sorted(self.topics):
            rec = self.topics[name]
            note = (
                f'  incompatible QoS pubs: {rec.incompatible_qos}' if rec.incompatible_qos else ''
            )
            if rec.batches:
                note += f'  ({rec.batches} batches unpacked into their topics)'
            lines.append(
                f'  {name:<{width}}  {rec.written:>8}  {rec.lost:>6}  {rec.msgtype} / {rec.qos}'
                + note
            )
        lines.append(f'  total: {self.written} written, {self.lost} known lost')
        if self.failure:
            not_written = sum(t.not_written for t in self.topics.values())
            lines.append(f'  FAILED: {self.failure}; {not_written} received not written')
        for name, reason in sorted(self.skipped.items()):
            lines.append(f'  not recorded {name}: {reason}')
        for name in self.missing:
            lines.append(f'  never appeared: {name}')
        return '\n'.join(lines)


def stamp_ros_distro(path: str | Path, distro: str = '') -> None:
    """Name the recording's ROS distro in metadata.yaml, as rosbag2 does (`ros2 bag info`).

    rosbags' Writer names itself there ('rosbags'); `distro` defaults to $ROS_DISTRO, else
    'jazzy', the distro of the suite's wheels.
    """
    file = Path(path) / 'metadata.yaml'
    data = yaml.safe_load(file.read_text())
    data['rosbag2_bagfile_information']['ros_distro'] = (
        distro or os.environ.get('ROS_DISTRO') or 'jazzy'
    )
    file.write_text(yaml.safe_dump(data, sort_keys=False))


class BagRecorder:
    """Record topics to ``output`` (a new folder). See the module docstring."""

    def __init__(
        self,
        output: str | Path,
        topics: Sequence[str] = (),
        *,
        all_topics: bool = False,
        profile: RecordProfile | None = None,
        qos: str = 'auto',
        depth: int = 1000,
        rescan_period: float = 0.25,
        node_name: str = 'jimi_bag_recorder',
        use_sim_time: bool = False,
    ) -> None:
        self.path = Path(output)
        if self.path.exists():
            raise OutputExistsError(f'output folder {str(self.path)!r} exists; not overwriting')
        if not (topics or all_topics or profile):
            raise CliError('nothing to record: give topics, -a or --profile')
        if depth < 1:
            raise CliError(f'depth = {depth} must be >= 1 (subscription queue length)')
        if not rescan_period > 0.0:
            raise CliError(f'rescan_period = {rescan_period} s must be > 0')
        self.requested = [absolute(t) for t in topics]
        self.all_topics = all_topics
        self.profile = profile
        self.qos_choice = qos
        self.depth = depth
        self.rescan_period = rescan_period
        self.node_name = node_name
        self.use_sim_time = use_sim_time
        self._store = workspace_typestore()
        self._lock = threading.Lock()
        self._writer: Writer | None = None
        self._cli: CliNode | None = None
        self._connections: dict[str, Any] = {}
        self._subscriptions: dict[str, Any] = {}
        self._events: dict[str, tuple[PolledSubscriptionEvents, TopicRecord]] = {}
        self._summary = RecordSummary(self.path)
        self._started = 0.0
        self._batched: set[str] = set()  # topics that come in telemetry batches
        self._awaiting: dict[str, float] = {}  # telemetry topic -> when subscribed [monotonic]
        self._batch_sequence: dict[str, int] = {}  # telemetry topic -> next expected
        self.failure = ''  # set when the bag cannot be written any more (then nothing is)

    # -- public API ---------------------------------------------------------------------------
    def start(self) -> None:
        """Open the bag, create the node, subscribe to what is there and keep scanning."""
        writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        try:
            writer.open()
        except WriterError as exc:
            raise OutputExistsError(str(exc)) from None
        self._writer = writer
        # The suite's executor (JIMI_EXECUTOR, default the EventsExecutor: 2.5x less CPU per
        # message than the SingleThreadedExecutor, bench/bag_record.py; the demo graph records
        # ~12 000 messages per simulated second). QoS events are polled either way.
        self._cli = CliNode(self.node_name, executor=executor_kind())
        node = self._cli.node
        if self.use_sim_time:
            node.set_parameters([Parameter('use_sim_time', Parameter.Type.BOOL, True)])
        self._started = time.monotonic()
        # Wall (steady) time: with use_sim_time a paused simulator would stop the re-scan too.
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        node.create_timer(self.rescan_period, self._scan, clock=steady)
        heap.settle()  # a full collection would stall the takes for tens of ms

    def stop(self) -> RecordSummary:
        """Stop recording, close the bag (metadata written) and return the summary."""
        if self._cli is not None:
            self._take_events()  # the last losses, before the subscriptions go
            for events, _ in self._events.values():
                events.destroy()
            self._events.clear()
            self._cli.close()
            self._cli = None
        with self._lock:
            if self._writer is not None:
                try:
                    self._writer.close()
                    stamp_ros_distro(self.path)
                except (WriterError, OSError) as exc:
                    self.failure = self.failure or f'closing the bag failed: {exc}'
                self._writer = None
            self._summary.failure = self.failure
            self._summary.duration = time.monotonic() - self._started if self._started else 0.0
            self._summary.missing = [t for t in self.requested if t not in self._summary.topics]
            return self._summary

    @property
    def summary(self) -> RecordSummary:
        """The live summary (counts so far)."""
        return self._summary

    def __enter__(self) -> BagRecorder:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    # -- internals (executor thread) ----------------------------------------------------------
    def wanted(self, topic: str) -> bool:
        """True if ``topic`` is to be recorded."""
        if self.all_topics or topic in self.requested:
            return True
        return self.profile is not None and self.profile.matches(topic)

    def _scan(self) -> None:
        if self._cli is None:
            return
        self._take_events()
        node = self._cli.node
        graph = node.get_topic_names_and_types()
        for topic, types in graph:  # telemetry first: it may carry the other topics
            if BATCH_TYPE in types and topic not in self._subscriptions:
                self._subscribe_batches(topic)
        now = time.monotonic()
        if any(now - since < BATCH_WAIT for since in self._awaiting.values()):
            return  # their first batches will say which topics they carry
        for topic, types in graph:
            if topic in self._subscriptions or topic in self._summary.skipped:
                continue
            if topic in self._batched or BATCH_TYPE in types:
                continue
            if not self.wanted(topic) or node.count_publishers(topic) == 0:
                continue
            self._subscribe(topic, types[0])

    def _subscribe(self, topic: str, type_name: str) -> None:
        assert self._cli is not None
        node = self._cli.node
        try:
            cls = resolve_type(type_name)
            ensure_type(self._store, type_name)
        except (UnknownTypeError, TypesysError) as exc:
            self._summary.skipped[topic] = str(exc)
            node.get_logger().warning(f'not recording {topic}: {exc}')
            return
        qos = qos_for(node, topic, self.qos_choice, self.depth)
        qos_text = qos.reliability.name.lower()
        if qos.durability.name == 'TRANSIENT_LOCAL':
            qos_text += ' transient_local'
        record = TopicRecord(topic, type_name, qos_text)
        offered = [
            qos_to_bag(info.qos_profile) for info in node.get_publishers_info_by_topic(topic)
        ]
        with self._lock:
            if self._writer is None:
                return
            self._connections[topic] = self._writer.add_connection(
                topic, type_name, typestore=self._store, offered_qos_profiles=offered
            )
            self._summary.topics[topic] = record
        clock = node.get_clock()

        def on_message(data: bytes) -> None:
            self._write(topic, record, clock.now().nanoseconds, data)

        # No event handlers in the wait set (not even rclpy's default ones): polled instead.
        no_handlers = SubscriptionEventCallbacks(use_default_callbacks=False)
        subscription = node.create_subscription(
            cls, topic, on_message, qos, raw=True, event_callbacks=no_handlers
        )
        self._subscriptions[topic] = subscription
        self._events[topic] = (PolledSubscriptionEvents(subscription), record)

    def _subscribe_batches(self, topic: str) -> None:
        """Subscribe a container's telemetry (MessageBatch) and unpack it into the bag."""
        assert self._cli is not None
        from jimi_msgs.msg import MessageBatch  # type: ignore[attr-defined]

        node = self._cli.node
        record = TopicRecord(topic, BATCH_TYPE, 'reliable (telemetry batches)')
        self._summary.topics[topic] = record
        self._awaiting[topic] = time.monotonic()

        def on_batch(raw: bytes) -> None:
            self._awaiting.pop(topic, None)
            try:
                batch = batch_cdr.decode(raw)
            except ValueError as exc:
                record.lost += 1
                node.get_logger().error(f'{topic}: {exc}', throttle_duration_sec=1.0)
                return
            self._on_batch(topic, record, batch)

        no_handlers = SubscriptionEventCallbacks(use_default_callbacks=False)
        subscription = node.create_subscription(  # raw: decoded by batch_cdr (fast)
            MessageBatch, topic, on_batch, BATCH_QOS, raw=True, event_callbacks=no_handlers
        )
        self._subscriptions[topic] = subscription
        self._events[topic] = (PolledSubscriptionEvents(subscription), record)

    def _on_batch(self, telemetry: str, batch_record: TopicRecord, batch: batch_cdr.Batch) -> None:
        expected = self._batch_sequence.get(telemetry)
        if expected is not None and batch.sequence != expected:
            batch_record.lost += (batch.sequence - expected) & 0xFFFFFFFF  # batches missed
        self._batch_sequence[telemetry] = (batch.sequence + 1) & 0xFFFFFFFF
        batch_record.lost += batch.dropped
        batch_record.batches += 1
        for name in batch.topics:  # counted per batch, not per message
            if name not in self._batched:
                self._batched.add(name)
                self._unsubscribe(name)
        data = batch.data
        start = 0
        for index, stamp, end in zip(
            batch.topic_index.tolist(), batch.stamps.tolist(), batch.ends.tolist(), strict=True
        ):
            name = batch.topics[index]
            chunk = data[start:end]
            start = end
            if not self.wanted(name):
                continue
            record = self._summary.topics.get(name)
            if record is None:
                record = self._batched_connection(name, batch.types[index])
                if record is None:
                    continue
            self._write(name, record, stamp, bytes(chunk))

    def _batched_connection(self, topic: str, type_name: str) -> TopicRecord | None:
        """The bag connection of a topic that arrives in batches (None: not recordable)."""
        assert self._cli is not None
        node = self._cli.node
        try:
            ensure_type(self._store, type_name)
        except (UnknownTypeError, TypesysError) as exc:
            self._summary.skipped[topic] = str(exc)
            return None
        infos = node.get_publishers_info_by_topic(topic)
        offered = [qos_to_bag(info.qos_profile) for info in infos]
        reliable = all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos)
        record = TopicRecord(topic, type_name, 'reliable' if reliable else 'best_effort')
        with self._lock:
            if self._writer is None:
                return None
            self._connections[topic] = self._writer.add_connection(
                topic, type_name, typestore=self._store, offered_qos_profiles=offered
            )
            self._summary.topics[topic] = record
        return record

    def _write(self, topic: str, record: TopicRecord, stamp: int, data: bytes) -> None:
        """Write one message (stamp [ns]); a bag that fails stops taking any (counted)."""
        with self._lock:
            if self._writer is None:
                return
            if self.failure:
                record.not_written += 1
                return
            try:
                self._writer.write(self._connections[topic], stamp, data)
            except (WriterError, OSError) as exc:  # e.g. disk full: stop, do not hide
                self.failure = f'writing {topic} failed: {exc}'
                record.not_written += 1
                if self._cli is not None:
                    self._cli.node.get_logger().error(self.failure)
                return
            record.written += 1

    def _unsubscribe(self, topic: str) -> None:
        """Drop an individual subscription (the topic now comes in batches)."""
        subscription = self._subscriptions.pop(topic, None)
        if subscription is None or self._cli is None:
            return
        events = self._events.pop(topic, None)
        if events is not None:
            events[1].lost += events[0].take()[0]
            events[0].destroy()
        self._cli.node.destroy_subscription(subscription)

    def _take_events(self) -> None:
        """Add the middleware's lost / incompatible counts since the last take."""
        assert self._cli is not None
        for topic, (events, record) in list(self._events.items()):
            lost, incompatible, policy = events.take()
            record.lost += lost
            if incompatible:
                record.incompatible_qos += incompatible
                self._cli.node.get_logger().warning(
                    f'{topic}: a publisher has incompatible QoS '
                    f'(policy {qos_policy_name_from_kind(policy)})'
                )
