"""Intra-process communication for nodes composed into one process (rclcpp's, for rclpy).

rclpy has no intra-process transport: two nodes in one process exchange every message through
DDS, ~100 us of CPU per hop on the robot's computer, so a 1 kHz graph of ~10 hops per period
needs a core for its middleware alone. rclcpp answers this with intra-process communication and
ros2_control with one loop over shared state; this module is the former for rclpy:

- Nodes create their high-rate publishers and subscriptions through `create_publisher` /
  `create_subscription` (same arguments as rclpy's). Alone, those ARE rclpy's (DDS).
- A composition container calls `install(context)` before it builds its nodes and
  `finalize(context)` after. Then a publish hands the message object to every subscription of
  the same topic in the process, in the publishing thread, depth first (the subscriber may
  publish in turn: a chain of co-located nodes runs in one go, like a ros2_control update),
  and goes to DDS too when (and only when) a subscriber outside the process is matched. A
  subscription whose topic no node of the process publishes stays a DDS subscription.
- Callbacks of one node are serialized by that node's lock (`node_lock`), whichever thread
  delivers; nodes take it in their own timers too (`create_timer`). The publish graph of the
  suite is acyclic (sensor -> estimator -> controller -> driver), so the nested locks cannot
  deadlock.
- A subscription made with `lane=CONTROL` or `lane=MONITOR` (a heavy callback: a state
  estimator, a controller; an estimator only logged) is not run in the publishing call: the
  message waits in the subscription's slot, a newer one replaces it (counted `superseded`:
  KEEP_LAST 1), and the container's I/O loop runs the slots, one callback between two passes
  over its sockets (io_loop.IoLoop.set_background): the CONTROL slots first, in the order they
  filled, then the MONITOR ones. So the fast path (driver -> torque loop -> driver, lane
  IN_CALL) answers each board sample within one heavy callback, the control chain comes next,
  and when the host falls behind the heavy nodes skip to the newest sample instead of
  queueing. Without a runner (`set_runner`) every lane is delivered in the call.
- Until `finalize` (the container still building its nodes) a publish reaches no co-located
  subscription (counted `unready`): a half-built node must not run its callbacks.
- A subscriber callback that raises does not reach the publisher (a driver's I/O thread must
  not die of an estimator's bug): it is counted on the subscription (`errors`), logged
  (throttled) and the delivery goes on.
- `Telemetry` (telemetry.py) can tap every intra-process publish, for a recorder that takes
  them in batches instead of ~12 000 DDS messages a second. A message that goes to the tap or
  to DDS is serialized once, by its compiled serializer (cdr.py).

Topic names are resolved with the node's namespace and remappings (node.resolve_topic_name),
so a composed node keeps the names it has alone. QoS does not apply to intra-process delivery
(nothing queues: IN_CALL runs at once, a CONTROL or MONITOR slot holds the newest message).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
import threading
import time
from typing import Any
import weakref

from jimi_common import cdr

_BUSES: weakref.WeakKeyDictionary[Any, IntraProcessBus] = weakref.WeakKeyDictionary()
_LOCKS: weakref.WeakKeyDictionary[Any, threading.RLock] = weakref.WeakKeyDictionary()
_LOCKS_GUARD = threading.Lock()
COUNT_REFRESH = 0.5  # how often a publisher re-reads its DDS subscriber count [s]
IN_CALL, CONTROL, MONITOR = 0, 1, 2  # subscription lanes (module docstring)


def node_lock(node: Any) -> threading.RLock:
    """The lock that serializes one node's callbacks (created on first use)."""
    with _LOCKS_GUARD:
        lock = _LOCKS.get(node)
        if lock is None:
            lock = _LOCKS[node] = threading.RLock()
        return lock


@dataclass
class LocalSubscription:
    """One intra-process subscription: its node, callback and what went wrong in it."""

    node: Any
    topic: str
    msg_type: Any
    callback: Callable[[Any], None]
    qos: Any
    lock: threading.RLock
    lane: int = 0  # IN_CALL, CONTROL or MONITOR (module docstring)
    delivered: int = 0
    superseded: int = 0  # waiting messages replaced by a newer one before they ran
    errors: int = 0
    last_error: str = ''
    dds: Any = None  # the rclpy subscription, when no co-located node publishes the topic
    _last_log: float = field(default=-1e9, repr=False)

    def deliver(self, msg: Any) -> None:
        """Run the callback under the node's lock; a raised error is counted, not passed on."""
        with self.lock:
            try:
                self.callback(msg)
            except Exception as exc:  # noqa: BLE001 (counted, logged: see the module docstring)
                self.errors += 1
                self.last_error = f'{type(exc).__name__}: {exc}'
                now = time.monotonic()
                if now - self._last_log > 1.0:
                    self._last_log = now
                    self.node.get_logger().error(
                        f'{self.topic} callback failed ({self.errors} so far): {self.last_error}'
                    )
                return
            self.delivered += 1


class IntraProcessPublisher:
    """A publisher that hands messages to co-located subscriptions, and to DDS when needed."""

    def __init__(self, bus: IntraProcessBus, node: Any, msg_type: Any, topic: str, qos: Any):
        self.bus = bus
        self.topic = topic
        self.msg_type = msg_type
        self.dds = node.create_publisher(msg_type, topic, qos)  # outside subscribers
        self._serialize = cdr.serializer(msg_type)
        self.topic_name = self.dds.topic_name
        self._remote = 0
        self._checked = -1e9
        self.published = 0

    def publish(self, msg: Any) -> None:
        """Deliver to the process's subscriptions, then to DDS if a remote one is matched."""
        if self.bus.closed:  # the container is tearing its nodes down
            return
        self.published += 1
        bus = self.bus
        if not bus.finalized:  # the container is still building its nodes: none is ready
            bus.unready += 1
        else:
            for sub in bus.subscriptions(self.topic_name):
                if sub.lane and bus.runner is not None:
                    bus.defer(sub, msg)
                else:
                    sub.deliver(msg)
        now = time.monotonic()
        if now - self._checked > COUNT_REFRESH:
            self._checked = now
            # Our own co-located subscriptions hold no DDS reader of this topic (finalize), so
            # every matched reader is outside the process.
            self._remote = self.dds.get_subscription_count()
        tap = bus.tap
        tapped = tap is not None and tap.active
        if not (tapped or self._remote):
            return
        data = self._serialize(msg)  # once, for the tap and DDS both
        if tapped:
            tap.record(self.topic_name, self.msg_type, data)
        if self._remote:
            self.dds.publish(data)

    def get_subscription_count(self) -> int:
        """DDS subscribers (outside the process) plus co-located ones."""
        return self.dds.get_subscription_count() + len(self.bus.subscriptions(self.topic_name))

    def destroy(self) -> None:
        """Release the DDS publisher."""
        self.bus.remove_publisher(self)
        self.dds.destroy()


class IntraProcessBus:
    """Topic -> co-located subscriptions of one rclpy context (see the module docstring)."""

    def __init__(self) -> None:
        self._subs: dict[str, list[LocalSubscription]] = {}
        self._pubs: dict[str, list[IntraProcessPublisher]] = {}
        self._lock = threading.Lock()
        self.finalized = False
        self.unready = 0  # publishes before finalize, not handed to half-built nodes
        self.closed = False  # set by close(): publishing does nothing any more
        self.tap: Any = None  # a Telemetry recorder of every publish, or None
        self.runner: Callable[[], None] | None = None  # wakes whoever runs deferred slots
        # one slot dict per deferred lane (CONTROL, MONITOR), in fill order
        self._pending: tuple[dict[int, tuple[LocalSubscription, Any]], ...] = ({}, {})
        self._pending_lock = threading.Lock()

    def set_runner(self, wake: Callable[[], None]) -> None:
        """Let CONTROL and MONITOR slots wait for `run_pending`; `wake()` runs on each fill."""
        self.runner = wake

    def defer(self, sub: LocalSubscription, msg: Any) -> None:
        """Put `msg` in the subscription's slot (a newer message replaces a waiting one)."""
        with self._pending_lock:
            key, slots = id(sub), self._pending[sub.lane - 1]
            if key in slots:
                sub.superseded += 1
            slots[key] = (sub, msg)  # an existing slot keeps its place in the order
        wake = self.runner
        if wake is not None:
            wake()

    def run_pending(self) -> bool:
        """Run the oldest filled slot of the first lane that has one; True while more wait."""
        with self._pending_lock:
            slots = next((lane for lane in self._pending if lane), None)
            if slots is None:
                return False
            sub, msg = slots.pop(next(iter(slots)))
        if not self.closed:
            sub.deliver(msg)
        return any(self._pending)

    def subscriptions(self, topic: str) -> list[LocalSubscription]:
        """The co-located subscriptions of a resolved topic name."""
        return self._subs.get(topic, [])

    def topics(self) -> list[str]:
        """Resolved names of the topics published in this process through the bus."""
        return sorted(self._pubs)

    def topic_types(self) -> dict[str, Any]:
        """Resolved topic name -> message type, of every topic published through the bus."""
        with self._lock:
            return {t: pubs[0].msg_type for t, pubs in sorted(self._pubs.items()) if pubs}

    def add_publisher(self, pub: IntraProcessPublisher) -> None:
        """Register a publisher; after finalize, its topic's DDS readers here are released.

        (A lifecycle node creates its publishers when configured, maybe after finalize: its
        co-located subscribers then take the messages directly, not twice.)
        """
        with self._lock:
            self._pubs.setdefault(pub.topic_name, []).append(pub)
            unwire = [s for s in self._subs.get(pub.topic_name, []) if s.dds is not None]
        for sub in unwire:
            sub.node.destroy_subscription(sub.dds)
            sub.dds = None

    def remove_publisher(self, pub: IntraProcessPublisher) -> None:
        """Forget a destroyed publisher; a topic left without one goes back to DDS."""
        with self._lock:
            pubs = self._pubs.get(pub.topic_name, [])
            if pub in pubs:
                pubs.remove(pub)
            if pubs:
                return
            self._pubs.pop(pub.topic_name, None)
            rewire = list(self._subs.get(pub.topic_name, [])) if self.finalized else []
        for sub in rewire:
            self._wire(sub)

    def add_subscription(self, sub: LocalSubscription) -> None:
        """Register a subscription; after finalize it is wired at once."""
        with self._lock:
            self._subs[sub.topic] = [*self._subs.get(sub.topic, []), sub]
            wire = self.finalized
        if wire:
            self._wire(sub)

    def remove_subscription(self, sub: LocalSubscription) -> None:
        """Forget a subscription (and its DDS reader, if it had one)."""
        with self._lock:
            self._subs[sub.topic] = [s for s in self._subs.get(sub.topic, []) if s is not sub]
        with self._pending_lock:
            for slots in self._pending:
                slots.pop(id(sub), None)
        if sub.dds is not None:
            sub.node.destroy_subscription(sub.dds)
            sub.dds = None

    def finalize(self) -> None:
        """Every node is built: topics nobody here publishes get DDS subscriptions."""
        with self._lock:
            self.finalized = True
            subs = [s for group in self._subs.values() for s in group]
        for sub in subs:
            self._wire(sub)

    def _wire(self, sub: LocalSubscription) -> None:
        if sub.topic in self._pubs or sub.dds is not None:
            return
        sub.dds = sub.node.create_subscription(sub.msg_type, sub.topic, sub.deliver, sub.qos)

    def close(self) -> None:
        """Stop delivering, before the container destroys its nodes.

        I/O threads of the nodes still being destroyed must not call into destroyed ones.
        """
        self.closed = True

    def report(self) -> dict[str, Any]:
        """Counts for diagnostics: per topic, messages delivered and callback errors."""
        out: dict[str, Any] = {}
        for topic, subs in sorted(self._subs.items()):
            out[topic] = {
                'subscriptions': len(subs),
                'delivered': sum(s.delivered for s in subs),
                'superseded': sum(s.superseded for s in subs),
                'errors': sum(s.errors for s in subs),
                'dds': sum(s.dds is not None for s in subs),
            }
        return out


def install(context: Any) -> IntraProcessBus:
    """Give a context (a composition container's) its bus; nodes built after it use it."""
    bus = _BUSES.get(context)
    if bus is None:
        bus = _BUSES[context] = IntraProcessBus()
    return bus


def bus_for(context: Any) -> IntraProcessBus | None:
    """The bus of a context, or None (a node running alone)."""
    return _BUSES.get(context)


def finalize(context: Any) -> None:
    """After the container built its nodes: wire the subscriptions (see IntraProcessBus)."""
    bus = _BUSES.get(context)
    if bus is not None:
        bus.finalize()


def create_publisher(node: Any, msg_type: Any, topic: str, qos: Any) -> Any:
    """Rclpy's create_publisher, intra-process when the node's context has a bus."""
    bus = bus_for(node.context)
    if bus is None:
        return node.create_publisher(msg_type, topic, qos)
    pub = IntraProcessPublisher(bus, node, msg_type, topic, qos)
    bus.add_publisher(pub)
    return pub


def create_subscription(
    node: Any,
    msg_type: Any,
    topic: str,
    callback: Callable[[Any], None],
    qos: Any,
    lane: int = 0,
) -> Any:
    """Rclpy's create_subscription, intra-process when the node's context has a bus.

    `lane`: IN_CALL (0), or composed, CONTROL / MONITOR: the callback runs after the fast path
    on the newest message (see the module docstring); alone it changes nothing (the executor
    runs every callback).
    Returns the rclpy subscription (alone) or the LocalSubscription (composed).
    """
    if lane not in (IN_CALL, CONTROL, MONITOR):
        raise ValueError(f'lane = {lane!r}: allowed IN_CALL (0), CONTROL (1), MONITOR (2)')
    bus = bus_for(node.context)
    lock = node_lock(node)
    if bus is None:

        def locked(msg: Any) -> None:
            with lock:
                callback(msg)

        return node.create_subscription(msg_type, topic, locked, qos)
    sub = LocalSubscription(
        node, node.resolve_topic_name(topic), msg_type, callback, qos, lock, lane
    )
    bus.add_subscription(sub)
    return sub


def destroy_publisher(node: Any, pub: Any) -> None:
    """Destroy a publisher made by `create_publisher` (either kind)."""
    if isinstance(pub, IntraProcessPublisher):
        pub.destroy()
    else:
        node.destroy_publisher(pub)


def destroy_subscription(node: Any, sub: Any) -> None:
    """Destroy a subscription made by `create_subscription` (either kind)."""
    if isinstance(sub, LocalSubscription):
        bus = bus_for(node.context)
        if bus is not None:
            bus.remove_subscription(sub)
    else:
        node.destroy_subscription(sub)


def create_timer(node: Any, period: float, callback: Callable[[], None], **kwargs: Any) -> Any:
    """Rclpy's create_timer with the callback under the node's lock (see the module docstring)."""
    lock = node_lock(node)

    def locked() -> None:
        with lock:
            callback()

    return node.create_timer(period, locked, **kwargs)
