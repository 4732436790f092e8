"""``BagPlayer``: republish a bag with its original timing scaled by ``rate``.

Message ``i`` is published at wall time ``t_start + (t_i - t_0) / rate`` (``t_i`` the recorded
receive time [ns]), as the recorded serialized bytes (no decode). With ``clock_hz`` > 0 the
bag time is also published on ``/clock`` (rosgraph_msgs/Clock) at that rate [Hz], so nodes
with ``use_sim_time`` follow the bag. Publishers take the QoS the recorded publishers offered
(reliability, durability), so latched and sensor-data topics replay as they were recorded.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
import time
from typing import Any

from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock

from jimi_bringup.bag.info import open_reader
from jimi_bringup.bag.qos import qos_from_bag
from jimi_bringup.cli.conversions import resolve_type
from jimi_bringup.cli.errors import CliError, UnknownTypeError
from jimi_bringup.cli.graph import CliNode, absolute

_NS = 1_000_000_000


@dataclass
class PlaySummary:
    """What a playback published."""

    published: dict[str, int] = field(default_factory=dict)  # topic -> messages
    skipped: dict[str, str] = field(default_factory=dict)  # topic -> reason not played
    clock_messages: int = 0
    loops: int = 0


def due_offset(stamp_ns: int, first_ns: int, rate: float) -> float:
    """Wall time [s] after the playback start at which a message stamped ``stamp_ns`` is due."""
    if not rate > 0.0:
        raise CliError(f'rate = {rate} must be > 0')
    return (stamp_ns - first_ns) / _NS / rate


class BagPlayer:
    """Play the bag at ``path``; ``run()`` blocks until the end (or ``stop()``)."""

    def __init__(
        self,
        path: str | Path,
        *,
        rate: float = 1.0,
        topics: Sequence[str] = (),
        clock_hz: float = 0.0,
        loop: bool = False,
        wait_subscribers: float = 0.0,
        node_name: str = 'jimi_bag_player',
    ) -> None:
        if not rate > 0.0:
            raise CliError(f'--rate {rate} must be > 0')
        if clock_hz < 0.0:
            raise CliError(f'--clock {clock_hz} Hz must be >= 0')
        self.path = Path(path)
        self.rate = rate
        self.topics = {absolute(t) for t in topics}
        self.clock_hz = clock_hz
        self.loop = loop
        self.wait_subscribers = wait_subscribers
        self.node_name = node_name
        self._stop = False
        open_reader(self.path).close()  # NotABagError early

    def stop(self) -> None:
        """Ask ``run()`` to return (thread- and signal-safe)."""
        self._stop = True

    def run(self, on_publish: Callable[[str, int, float], None] | None = None) -> PlaySummary:
        """Publish the bag; ``on_publish(topic, stamp_ns, late_s)`` is called after each message.

        ``late_s`` [s] is how much later than its scheduled wall time the message went out.
        """
        summary = PlaySummary()
        cli = CliNode(self.node_name)
        try:
            reader = open_reader(self.path)
            try:
                publishers = self._publishers(cli, reader, summary)
                if self.wait_subscribers > 0.0:
                    self._wait_for_subscribers(publishers)
                clock_pub = (
                    cli.node.create_publisher(Clock, '/clock', 10) if self.clock_hz else None
                )
                conns = [c for c in reader.connections if c.topic in publishers]
                while not self._stop:
                    self._play_once(reader, conns, publishers, clock_pub, summary, on_publish)
                    summary.loops += 1
                    if not self.loop:
                        break
            finally:
                reader.close()
            time.sleep(0.2)  # let reliable samples go out before the node disappears
        finally:
            cli.close()
        return summary

    def _publishers(self, cli: CliNode, reader: Any, summary: PlaySummary) -> dict[str, Any]:
        publishers: dict[str, Any] = {}
        for conn in reader.connections:
            if self.topics and conn.topic not in self.topics:
                continue
            if conn.topic in publishers:
                continue
            try:
                cls = resolve_type(conn.msgtype)
            except UnknownTypeError as exc:
                summary.skipped[conn.topic] = str(exc)
                continue
            offered = getattr(conn.ext, 'offered_qos_profiles', [])
            qos = qos_from_bag(offered[0], depth=100) if offered else QoSProfile(depth=100)
            publishers[conn.topic] = cli.node.create_publisher(cls, conn.topic, qos)
            summary.published[conn.topic] = 0
        missing = self.topics - set(publishers) - set(summary.skipped)
        if missing:
            summary.skipped.update({t: 'not in the bag' for t in missing})
        return publishers

    def _wait_for_subscribers(self, publishers: dict[str, Any]) -> None:
        deadline = time.monotonic() + self.wait_subscribers
        while time.monotonic() < deadline and not self._stop:
            if all(p.get_subscription_count() > 0 for p in publishers.values()):
                return
            time.sleep(0.02)

    def _play_once(
        self,
        reader: Any,
        conns: list[Any],
        publishers: dict[str, Any],
        clock_pub: Any,
        summary: PlaySummary,
        on_publish: Callable[[str, int, float], None] | None,
    ) -> None:
        start_wall = time.monotonic()
        t0: int | None = None
        clock_period = 1.0 / self.clock_hz if self.clock_hz else 0.0
        next_clock = 0.0
        for conn, stamp, data in reader.messages(connections=conns):
            if t0 is None:
                t0 = stamp
            due = start_wall + due_offset(stamp, t0, self.rate)
            while not self._stop:
                now = time.monotonic()
                if clock_pub is not None and now >= next_clock:
                    bag_ns = t0 + int((now - start_wall) * self.rate * _NS)
                    clock_pub.publish(_clock(min(bag_ns, stamp)))
                    summary.clock_messages += 1
                    next_clock = now + clock_period
                if now >= due:
                    break
                wake = due if clock_pub is None else min(due, next_clock)
                time.sleep(max(0.0, min(wake - now, 0.1)))
            if self._stop:
                return
            if clock_pub is not None:
                clock_pub.publish(_clock(stamp))
                summary.clock_messages += 1
            publishers[conn.topic].publish(bytes(data))
            summary.published[conn.topic] += 1
            if on_publish is not None:
                on_publish(conn.topic, stamp, time.monotonic() - due)


def _clock(ns: int) -> Clock:
    msg = Clock()
    msg.clock.sec = ns // _NS
    msg.clock.nanosec = ns % _NS
    return msg
