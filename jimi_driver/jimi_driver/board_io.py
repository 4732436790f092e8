"""The driver's UDP socket to the boards, and the I/O loop that serves it.

`BoardSocket` binds the one socket every board talks to and sends packets on it (a send error
is counted, never raised: the boards' watchdogs make them safe). `ReceiveLoop` serves it on a
thread of its own (SCHED_FIFO when asked) or on a composed process's shared I/O loop: each
wake-up takes the datagram and all queued behind it, so a host that fell behind acts on the
newest states, and runs the session duties between them. A failure of the loop is not hidden:
every board is sent its safe output and the error is kept for the diagnostics.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
import os
import socket
import threading
import time
from typing import Any, NamedTuple

from jimi_driver.board_link import BoardLink
from jimi_driver.errors import SessionError
from jimi_driver.udp_queue import Datagram, take_queued
from jimi_hardware import protocol as proto

DRAIN_MAX = 64  # datagrams taken from the socket at once when the host fell behind [-]
HOUSEKEEPING_PERIOD = 0.005  # silence, heartbeat and session duties on a shared I/O loop [s]
MAX_BACKLOG_US = 5000  # STATUS older than this behind its board's newest is skipped [us]


class Received(NamedTuple):
    """A board's STATUS as it arrived, not acted on yet."""

    link: BoardLink
    packet: proto.Status
    received: float  # time.monotonic() at receipt [s]


class BoardSocket:
    """The UDP socket of the driver: bind, send, take what arrived."""

    def __init__(self, codec: Any, unknown_senders: Counter[str]) -> None:
        """Open nothing yet; send errors to no board are counted in `unknown_senders`."""
        self.codec = codec
        self.unknown_senders = unknown_senders
        self.sock: socket.socket | None = None

    @property
    def address(self) -> tuple[str, int]:
        """(ip, port) the socket is bound to."""
        if self.sock is None:
            raise SessionError('driver socket is not open (call open() first)')
        host, port = self.sock.getsockname()[:2]
        return str(host), int(port)

    def bind(self, host: str, port: int) -> None:
        """Open the socket on host:port (broadcast allowed, 2 MiB receive buffer).

        Raises SessionError naming the address when it cannot be bound.
        """
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_BROADCAST, 1)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 21)
        try:
            sock.bind((host, port))
        except OSError as exc:
            sock.close()
            raise SessionError(f'cannot bind {host}:{port}: {exc.strerror}') from None
        sock.settimeout(0.02)
        self.sock = sock

    def close(self) -> None:
        """Release the socket (no-op when closed)."""
        if self.sock is not None:
            self.sock.close()
            self.sock = None

    def send(self, link: BoardLink, packet: proto.Packet) -> None:
        """Send to the board's address, once known; a send error is counted on the board."""
        if self.sock is None or link.address is None:
            return
        try:
            self.sock.sendto(self.codec.encode(packet), link.address)
        except OSError as exc:  # network down: counted, the watchdogs make the board safe
            link.drops[f'send error: {exc.strerror}'] += 1

    def send_raw(self, packet: proto.Packet, target: tuple[str, int]) -> None:
        """Send to an address of no board yet (discovery); a send error is counted."""
        if self.sock is None:
            return
        try:
            self.sock.sendto(self.codec.encode(packet), target)
        except OSError as exc:
            self.unknown_senders[f'send to {target[0]}:{target[1]}: {exc.strerror}'] += 1

    def receive(self) -> list[Datagram]:
        """The next datagram (waiting up to the socket timeout) and every one queued behind.

        [] when the socket is closed, nothing came, or the stack reported an ICMP error.
        """
        sock = self.sock
        if sock is None:
            return []
        try:
            data, sender = sock.recvfrom(self.codec.max_packet_size)
        except TimeoutError:
            return []
        except OSError:  # ICMP errors surface here on some stacks; the socket stays usable
            return []
        first = (data, sender, time.monotonic())
        return take_queued(sock, first, DRAIN_MAX, self.codec.max_packet_size)


class ReceiveLoop:
    """Serves a `BoardSocket`: routes what arrives, runs the session duties between."""

    def __init__(
        self,
        sock: BoardSocket,
        route: Callable[[bytes, tuple[str, int], float], Received | None],
        on_status: Callable[[BoardLink, proto.Status, float], None],
        housekeeping: Callable[[float], None],
        make_safe: Callable[[], None],
        loop: Any = None,
    ) -> None:
        """Serve `sock` with these handlers; start nothing yet.

        route: decode one datagram and act on it, returning a board's STATUS instead;
        on_status: act on a STATUS; housekeeping(monotonic now): the periodic session duties;
        make_safe: send every board its safe output; loop: a composed process's
        jimi_common.io_loop.IoLoop to serve the socket on (None: a thread of its own).
        """
        self.sock = sock
        self.route = route
        self.on_status = on_status
        self.housekeeping = housekeeping
        self.make_safe = make_safe
        self.loop = loop
        self.thread_policy = 'normal'  # scheduling of the I/O thread (diagnostics)
        self.error = ''  # why the I/O thread died ('' while it runs)
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._housekeeping_duty: Any = None

    def open(self, host: str, port: int) -> None:
        """Bind the socket (SessionError if it cannot be) and clear a previous stop."""
        self.sock.bind(host, port)
        self._stop.clear()

    def start(self, realtime_priority: int) -> None:
        """Serve the open socket from now on, on the shared loop or a thread of its own."""
        if self.loop is not None:
            self.loop.request_priority(realtime_priority)
            self.loop.add_reader(self.sock.sock, self.receive_once, self._on_loop_error)
            self._housekeeping_duty = self.loop.add_periodic(
                HOUSEKEEPING_PERIOD, self.housekeeping
            )
            self.thread_policy = f'the container I/O loop ({self.loop.name})'
            return
        self._thread = threading.Thread(
            target=self._run, args=(realtime_priority,), name='motor-board-io', daemon=True
        )
        self._thread.start()

    def stop(self) -> None:
        """Stop serving (the thread joined) and release the socket."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
            self._thread = None
        if self.loop is not None and self.sock.sock is not None:
            self.loop.remove_reader(self.sock.sock)
        if self.loop is not None and self._housekeeping_duty is not None:
            self.loop.remove_periodic(self._housekeeping_duty)
            self._housekeeping_duty = None
        self.sock.close()

    def receive_once(self) -> None:
        """Take what arrived (waiting up to the socket timeout) and act on it."""
        # When the host falls behind, packets queue in the socket: take all that are there and
        # drop each board's STATUS older than MAX_BACKLOG behind its newest (counted
        # 'superseded'), so the loop catches up at once instead of running on seconds-old
        # states; a burst of a few periods (scheduling jitter) is still handled whole.
        arrived = self.sock.receive()
        statuses = []
        newest: dict[str, int] = {}  # board -> newest board time in this batch [us]
        for data, sender, received in arrived:
            status = self.route(data, (str(sender[0]), int(sender[1])), received)
            if status is not None:
                statuses.append(status)
                name, t = status.link.config.name, status.packet.board_time_us
                newest[name] = max(newest.get(name, t), t)
        for link, packet, received in statuses:
            if newest[link.config.name] - packet.board_time_us > MAX_BACKLOG_US:
                arrival = link.seq.classify(packet.sequence)  # received: not a lost packet
                # a duplicate or stale one stays counted as such; a fresh one as superseded
                link.drops['superseded (host behind)' if arrival.publish else arrival.value] += 1
                continue
            self.on_status(link, packet, received)

    def _on_loop_error(self, exc: BaseException) -> None:
        """The shared I/O loop's report of a failure in this driver's handler: made safe."""
        self.error = f'{type(exc).__name__}: {exc}'
        self.make_safe()

    def _run(self, priority: int) -> None:
        if priority > 0:
            try:  # this thread only: the 1 kHz path must not wait behind the rest of the host
                os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
                self.thread_policy = f'SCHED_FIFO {priority}'
            except (PermissionError, OSError) as exc:
                self.thread_policy = f'normal (SCHED_FIFO {priority} refused: {exc.strerror})'
        try:
            while not self._stop.is_set():
                self.receive_once()
                self.housekeeping(time.monotonic())
        except BaseException as exc:  # not hidden: made safe, reported, re-raised
            self.error = f'{type(exc).__name__}: {exc}'
            self.make_safe()
            raise
