"""An emulated motor board speaking the protocol (docs/protocol.md) over a real UDP socket.

Pure Python (no rclpy): used by the driver's tests and benchmark, and as the base of the
simulator's physics-backed `board_emulator` (which plugs its own `BoardPhysics`). The board:

- answers DISCOVER with ANNOUNCE, SESSION_START with SESSION_ACK (refusing limits outside its
  hardware range, another host's session, or another board id);
- streams STATUS at the session's rate to the host that opened the session;
- applies COMMANDs with the tighter of the command's and the session's limits, runs its own
  watchdog (zero duty and FAULT_COMMAND_TIMEOUT after `command_timeout_ms` without a command)
  and over-voltage trip (zero duty and FAULT_OVERVOLTAGE above the session's threshold);
- closes the session after `session_timeout_ms` of host silence or on SESSION_END;
- records every packet it receives (`received()`), so tests assert on what reached the board.

Fault injection (`FaultConfig`) acts on outgoing STATUS packets: loss, duplicates, reordering,
truncation, bad CRC, a foreign protocol version, and `silent` (nothing is sent at all).
"""

from __future__ import annotations

from collections import Counter, deque
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
import math
import random
import select
import socket
import threading
import time
from typing import Protocol

from jimi_hardware import protocol as proto
from jimi_hardware.board_config import BOARD_RATED_VOLTAGE
from jimi_hardware.codec import JIMI_V1, BoardCodec
from jimi_hardware.errors import DecodeError


@dataclass
class FaultConfig:
    """Probabilities in [0, 1] per outgoing STATUS packet; mutable while the board runs."""

    loss: float = 0.0  # packet not sent
    duplicate: float = 0.0  # packet sent twice
    reorder: float = 0.0  # packet held back and sent after the next one
    truncate: float = 0.0  # a random prefix of the packet is sent
    bad_crc: float = 0.0  # one payload byte is flipped after the CRC was computed
    wrong_version: float = 0.0  # encoded with protocol version PROTOCOL_VERSION + 1
    silent: bool = False  # the board sends nothing (link down); it keeps running
    seed: int = 0  # RNG seed: runs are reproducible


@dataclass(frozen=True)
class MotorSample:
    """What the board's sensors read at one status instant."""

    rotor_count: int  # raw rotor encoder count
    hypo_count: int  # raw hypocycloid encoder count
    motor_current: float  # [A]
    bus_voltage: float  # [V]
    rotor_velocity: float  # [rad/s]


class BoardPhysics(Protocol):
    """The plant behind an emulated board (the simulator plugs the robot's HypoSEA here)."""

    def step(self, dt: float, duty: float) -> MotorSample:
        """Advance by dt [s] with the applied PWM duty in [-1, 1]; return the sensor readings."""
        ...


@dataclass
class DcMotorPhysics:
    """A brushed-DC equivalent of the HypoSEA motor, optionally with a joint end stop.

    Quasi-static electrical part (L_m neglected): i = (duty v_bus - K_T w) / R_m; rotor
    I_r dw/dt = K_T i - b_r w - tau_e / G_er. Free joint: theta_e = 0 and theta_j =
    theta_r / G_er (the spring is unloaded). With `joint_stop` set, the joint cannot pass it on
    the side `stop_side` (-1: lower end, +1: upper end), nor `other_stop` on the other side;
    past a stop the rotor loads the spring linearly, theta_e = theta_r / G_er - stop, tau_e =
    spring_stiffness theta_e (a linearization of 4.4 around its incremental stiffness, 4.8.1:
    ~75 N m/rad).

    The encoders are incremental: they count from `rotor_zero` / `hypo_zero` [rad] (the
    power-up position), which the driver's calibration must find. Defaults: thesis Table 4.1
    (K_T 0.30 N m/A, R_m 2.64 ohm, 8192 counts/rev, G_er 17).
    """

    bus_voltage: float = 42.0  # [V], settable (over-voltage tests)
    K_T: float = 0.30  # [N m/A]
    R_m: float = 2.64  # [ohm]
    I_r: float = 1.2e-4  # [kg m^2]
    b_r: float = 2.0e-4  # [N m s/rad]
    G_er: float = 17.0  # [-]
    spring_stiffness: float = 75.0  # [N m/rad]
    counts_per_rev: int = 8192  # [counts/rev]
    joint_stop: float | None = None  # true joint angle of the end stop [rad]
    stop_side: int = -1  # -1: stop limits the joint from below, +1: from above
    other_stop: float | None = None  # the stop on the other side (a joint range) [rad]
    rotor_zero: float = 0.0  # true rotor angle at encoder power-up [rad]
    hypo_zero: float = 0.0  # hypocycloid encoder reading at zero deflection [rad]
    rotor_angle: float = 0.0  # true theta_r [rad]
    rotor_velocity: float = 0.0  # [rad/s]
    current: float = 0.0  # [A], override with `current_override` in tests
    current_override: float | None = None  # [A] reported instead of the model's current
    rotor_counts_sign: int = 1  # -1: an encoder wired backwards (counts against the motor)

    @property
    def spring_deflection(self) -> float:
        """theta_e [rad]: nonzero only while the joint is pressed against its stop."""
        free = self.rotor_angle / self.G_er
        for stop, side in ((self.joint_stop, self.stop_side), (self.other_stop, -self.stop_side)):
            if stop is not None and (free - stop) * side > 0.0:
                return free - stop
        return 0.0

    @property
    def joint_angle(self) -> float:
        """True theta_j = theta_r / G_er - theta_e [rad] (4.31, G_je = 1)."""
        return self.rotor_angle / self.G_er - self.spring_deflection

    def step(self, dt: float, duty: float) -> MotorSample:
        """Explicit Euler step of the rotor (dt <= 1 ms keeps it well inside stability)."""
        self.current = (duty * self.bus_voltage - self.K_T * self.rotor_velocity) / self.R_m
        load = self.spring_stiffness * self.spring_deflection / self.G_er
        accel = (self.K_T * self.current - self.b_r * self.rotor_velocity - load) / self.I_r
        # Semi-implicit in the (back-EMF + viscous) damping so that dt = 10 ms stays stable.
        tau = self.I_r * self.R_m / (self.K_T**2 + self.b_r * self.R_m)
        self.rotor_velocity += accel * dt * tau / (tau + dt)
        self.rotor_angle += self.rotor_velocity * dt
        scale = self.counts_per_rev / (2.0 * math.pi)
        current = self.current if self.current_override is None else self.current_override
        counts = round((self.rotor_angle - self.rotor_zero) * scale)
        return MotorSample(
            rotor_count=self.rotor_counts_sign * counts,
            hypo_count=round((self.spring_deflection + self.hypo_zero) * scale),
            motor_current=current,
            bus_voltage=self.bus_voltage,
            rotor_velocity=self.rotor_counts_sign * self.rotor_velocity,
        )


@dataclass(frozen=True)
class Received:
    """One packet as the board received it."""

    time: float  # board clock at receipt [s]
    sender: tuple[str, int]
    packet: proto.Packet


@dataclass(frozen=True)
class HardwareLimits:
    """What the board's hardware accepts in SESSION_START (48 V boards, SPEC.md section 5)."""

    max_current: float = 30.0  # [A]
    max_voltage: float = 48.0  # [V]
    max_status_rate_hz: int = 2000  # [Hz]


@dataclass
class _Session:
    host: tuple[str, int]
    config: proto.SessionStart
    sequence: int = 0
    last_host_time: float = 0.0  # [s] board clock of the last packet from the host
    last_command_time: float = -math.inf  # [s]
    command: proto.Command | None = None
    answered: int = 0  # newest STATUS sequence a COMMAND of this session named


@dataclass
class BoardCounters:
    """What the board did (read by tests)."""

    status_sent: int = 0  # STATUS packets handed to the socket (duplicates count twice)
    status_generated: int = 0  # distinct sequence numbers produced
    decode_errors: int = 0
    sessions_opened: int = 0
    sessions_timed_out: int = 0
    deadline_skips: int = 0  # status deadlines skipped because the thread ran late
    injected: Counter[str] = field(default_factory=Counter)  # fault kind -> packets affected


class EmulatedBoard:
    """One emulated motor board on its own UDP socket and thread."""

    def __init__(
        self,
        board_id: int,
        bind: tuple[str, int] = ('127.0.0.1', 0),
        physics: BoardPhysics | None = None,
        faults: FaultConfig | None = None,
        clock: Callable[[], float] = time.monotonic,
        firmware: tuple[int, int, int] = (1, 0, 0),
        counts_per_rev: int = 8192,
        hardware: HardwareLimits | None = None,
        status_log: int = 0,
        received_log: int = 200_000,
        codec: BoardCodec = JIMI_V1,
    ) -> None:
        """Bind the socket now; `start()` runs the board. `clock` [s] is the board clock.

        `status_log` > 0 keeps the last that many STATUS packets generated (`status_log()`);
        `received()` keeps the last `received_log` packets received (bounded for long runs; 0
        keeps none: a long-running emulator whose log nobody reads would hold ~2000 packets a
        second, and every one lengthens the garbage collector's full passes).
        """
        if not 0 <= board_id < 0xFFFF:
            raise ValueError(f'board_id = {board_id} out of range: allowed [0, 65534]')
        self.board_id = board_id
        self.codec = codec  # the wire format this board speaks (codec.py)
        if codec is not JIMI_V1 and (faults and faults.wrong_version):
            raise ValueError('fault wrong_version is a jimi_v1 packet: not with another codec')
        self.physics: BoardPhysics = physics or DcMotorPhysics(counts_per_rev=counts_per_rev)
        self.faults = faults or FaultConfig()
        self.clock = clock
        self.firmware = firmware
        self.counts_per_rev = counts_per_rev
        self.hardware = hardware or HardwareLimits()
        self.counters = BoardCounters()
        self.applied_duty = 0.0  # [-1, 1]
        self._bus_voltage = 0.0  # [V] of the last sample (a paced board's next duty needs it)
        self.fault_flags = 0
        self._rng = random.Random(self.faults.seed)
        self._held: bytes | None = None
        self._session: _Session | None = None
        self._received: deque[Received] = deque(maxlen=max(received_log, 1))
        self._status_log: deque[proto.Status] = deque(maxlen=max(status_log, 1))
        self._log_status = status_log > 0
        self._log_received = received_log > 0
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        self.sock.bind(bind)
        self.sock.setblocking(False)

    @property
    def address(self) -> tuple[str, int]:
        """(host, port) the board listens on."""
        host, port = self.sock.getsockname()[:2]
        return str(host), int(port)

    @property
    def answered(self) -> int:
        """Newest STATUS sequence named by a COMMAND of the open session (0 = none)."""
        session = self._session
        return session.answered if session is not None else 0

    def wait_readable(self, timeout: float) -> bool:
        """Wait up to timeout [s] (wall) for a packet on the socket (paced boards)."""
        readable, _, _ = select.select([self.sock], [], [], max(timeout, 0.0))
        return bool(readable)

    @property
    def session_open(self) -> bool:
        """A host holds a session."""
        return self._session is not None

    def received(self, kind: type | None = None) -> list[Received]:
        """Copy of the packets received so far (optionally only of one dataclass type)."""
        with self._lock:
            items = list(self._received)
        return [r for r in items if kind is None or isinstance(r.packet, kind)]

    def status_log(self) -> list[proto.Status]:
        """Copy of the logged STATUS packets (as generated, before fault injection)."""
        with self._lock:
            return list(self._status_log)

    def clear_received(self) -> None:
        """Forget the recorded packets."""
        with self._lock:
            self._received.clear()

    def start(self) -> EmulatedBoard:
        """Run the board in a daemon thread."""
        self._thread = threading.Thread(target=self._run, name=f'board-{self.board_id}')
        self._thread.daemon = True
        self._thread.start()
        return self

    def stop(self) -> None:
        """Stop the thread and close the socket."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        self.sock.close()

    def __enter__(self) -> EmulatedBoard:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    # -- the board loop ----------------------------------------------------------------------

    def _run(self) -> None:
        period = 1.0 / proto.STATUS_RATE_HZ
        next_status = self.clock()
        last_step = next_status
        while not self._stop.is_set():
            now = self.clock()
            session = self._session
            if session is not None:
                period = 1.0 / session.config.status_rate_hz
            timeout = max(0.0, next_status - now) if session is not None else 0.01
            readable, _, _ = select.select([self.sock], [], [], timeout)
            if readable:
                self._drain()
            now = self.clock()
            session = self._session
            if session is None:
                next_status = now
                last_step = now
                continue
            if now - session.last_host_time > session.config.session_timeout_ms * 1e-3:
                self.counters.sessions_timed_out += 1
                self._close_session()
                continue
            if now < next_status:
                continue
            behind = int((now - next_status) / period)
            if behind > 20:  # thread was descheduled: skip deadlines, never burst 20+ packets
                self.counters.deadline_skips += behind
                next_status += behind * period
            next_status += period
            dt = min(max(now - last_step, 0.0), 0.01)
            last_step = now
            self._send_status(session, now, dt)

    # -- paced from outside (lockstep: the caller owns time and the thread) ------------------

    def poll(self) -> None:
        """Handle every packet waiting on the socket and the session timeout (no thread).

        For a board paced by `emit_status` instead of `start()`: call it before each status and
        while no status is due (discovery and session set-up need it too).
        """
        self._drain()
        session = self._session
        if session is not None and (
            self.clock() - session.last_host_time > session.config.session_timeout_ms * 1e-3
        ):
            self.counters.sessions_timed_out += 1
            self._close_session()

    def emit_status(self, dt: float) -> int | None:
        """Send one STATUS stamped `clock()`, the physics having run the dt [s] up to it.

        The caller advances the board clock by dt first, and polls just before: the latest
        command drives this period (applied on receipt). Returns the STATUS sequence number,
        or None when no session is open (then the physics does not run: as on the
        free-running board, it advances only inside a session).
        """
        session = self._session
        if session is None:
            return None
        self._send_status(session, self.clock(), dt, apply_first=True)
        return session.sequence

    def _drain(self) -> None:
        while True:
            try:
                data, sender = self.sock.recvfrom(self.codec.max_packet_size)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:  # e.g. ICMP port unreachable reported on the socket
                return
            try:
                packet = self.codec.decode(data)
            except DecodeError:
                self.counters.decode_errors += 1
                continue
            now = self.clock()
            if self._log_received:
                with self._lock:
                    self._received.append(Received(now, sender, packet))
            self._handle(packet, sender, now)

    def _reply(self, packet: proto.Packet, to: tuple[str, int]) -> None:
        if self.faults.silent:
            return
        try:
            self.sock.sendto(self.codec.encode(packet), to)
        except OSError:
            pass  # host not listening (yet): UDP semantics, the host retries

    def _handle(self, packet: proto.Packet, sender: tuple[str, int], now: float) -> None:
        session = self._session
        if session is not None and sender == session.host:
            session.last_host_time = now
        match packet:
            case proto.Discover() if packet.board_id in (0xFFFF, self.board_id):
                announce = proto.Announce(
                    self.board_id,
                    self.firmware,
                    proto.PROTOCOL_VERSION,
                    self.counts_per_rev,
                    self.counts_per_rev,
                    self.hardware.max_status_rate_hz,
                    packet.nonce,
                )
                self._reply(announce, sender)
            case proto.SessionStart():
                self._reply(
                    proto.SessionAck(self.board_id, packet.session_id, self._accept(packet)),
                    sender,
                )
                if self._accept(packet) == proto.AckStatus.OK:
                    if session is None or session.config.session_id != packet.session_id:
                        self.counters.sessions_opened += 1
                    self._session = _Session(sender, packet, last_host_time=now)
                    self.applied_duty = 0.0
            case proto.Command() if session is not None and sender == session.host:
                if packet.session_id == session.config.session_id:
                    session.command = packet
                    session.last_command_time = now
                    session.answered = max(session.answered, packet.status_sequence)
            case proto.SessionEnd() if session is not None and sender == session.host:
                if packet.session_id == session.config.session_id:
                    self._close_session()
            case _:
                pass  # heartbeats only refresh liveness; foreign packets are ignored

    def _accept(self, start: proto.SessionStart) -> int:
        if start.board_id != self.board_id:
            return proto.AckStatus.WRONG_BOARD
        hw = self.hardware
        if (
            start.session_id == 0
            or not 0 < start.status_rate_hz <= hw.max_status_rate_hz
            or not 0.0 < start.max_current <= hw.max_current
            or not 0.0 <= start.max_duty <= 1.0
            or not 0.0 < start.max_voltage <= hw.max_voltage
            or not 0.0 < start.overvoltage <= BOARD_RATED_VOLTAGE
            or start.session_timeout_ms == 0
        ):
            return proto.AckStatus.BAD_CONFIG
        return proto.AckStatus.OK

    def _close_session(self) -> None:
        self._session = None
        self.applied_duty = 0.0

    def _duty(self, session: _Session, now: float, bus_voltage: float) -> tuple[float, int, int]:
        """Duty to apply, the mode executed and the fault bits (board-side safety)."""
        cfg = session.config
        cmd = session.command
        faults = 0
        if bus_voltage > cfg.overvoltage:
            faults |= proto.Fault.OVERVOLTAGE
        if cmd is None or now - session.last_command_time > cfg.command_timeout_ms * 1e-3:
            faults |= proto.Fault.COMMAND_TIMEOUT
        if faults or cmd is None or cmd.mode == proto.Mode.DISABLED:
            return 0.0, proto.Mode.DISABLED, faults
        max_duty = min(cfg.max_duty, cmd.max_duty) if cmd.max_duty > 0 else cfg.max_duty
        max_v = min(cfg.max_voltage, cmd.max_voltage) if cmd.max_voltage > 0 else cfg.max_voltage
        if cmd.mode == proto.Mode.DUTY:
            duty = cmd.setpoint
        elif cmd.mode == proto.Mode.VOLTAGE:
            duty = cmd.setpoint / bus_voltage if bus_voltage > 1.0 else 0.0
        else:  # CURRENT: open-loop estimate of the voltage needed (no inner loop emulated)
            max_i = (
                min(cfg.max_current, cmd.max_current) if cmd.max_current > 0 else cfg.max_current
            )
            current = min(max(cmd.setpoint, -max_i), max_i)
            duty = 2.64 * current / bus_voltage if bus_voltage > 1.0 else 0.0
        limit = min(max_duty, max_v / bus_voltage if bus_voltage > 1.0 else 0.0)
        if abs(duty) > limit:
            faults |= proto.Fault.LIMIT
            duty = math.copysign(limit, duty)
        return duty, cmd.mode, faults

    def _send_status(
        self, session: _Session, now: float, dt: float, apply_first: bool = False
    ) -> None:
        """Step the physics dt [s] and send the STATUS of board time `now` [s].

        A board applies a command on receipt. Free-running, the period closing now therefore
        ran the previous duty until the newest command arrived and that command's duty after
        it: the physics, one step per period, is driven by their time-weighted mean (the mean
        PWM voltage), and the STATUS reports the duty in force now. apply_first (paced, the
        board clock stopped while the host answers): the command that arrived before this call
        drove the whole period.
        """
        duty, mode, faults = self._duty(session, now, self._bus_voltage)
        if apply_first or dt <= 0.0:
            sample = self.physics.step(dt, duty)
        else:
            in_force = min(max((now - session.last_command_time) / dt, 0.0), 1.0)  # [-]
            previous = self.applied_duty
            sample = self.physics.step(dt, previous + in_force * (duty - previous))
        self._bus_voltage = sample.bus_voltage
        self.applied_duty = duty
        self.fault_flags = faults
        session.sequence = (session.sequence + 1) & 0xFFFFFFFF
        armed = mode != proto.Mode.DISABLED
        status = proto.Status(
            board_id=self.board_id,
            session_id=session.config.session_id,
            sequence=session.sequence,
            board_time_us=round(now * 1e6),  # int() truncated 1 ms steps to 999 us at times
            rotor_count=sample.rotor_count,
            hypo_count=sample.hypo_count,
            motor_current=sample.motor_current,
            bus_voltage=sample.bus_voltage,
            applied_duty=duty,
            rotor_velocity=sample.rotor_velocity,
            mode=mode,
            flags=proto.STATUS_FLAG_ARMED if armed else 0,
            fault_flags=faults,
            last_command_sequence=session.command.sequence if session.command else 0,
        )
        self.counters.status_generated += 1
        if self._log_status:
            with self._lock:
                self._status_log.append(status)
        self._emit(self.codec.encode(status), status, session.host)

    def _emit(self, data: bytes, status: proto.Status, host: tuple[str, int]) -> None:
        f, rng = self.faults, self._rng
        if f.silent:
            return
        injected = self.counters.injected
        if f.loss and rng.random() < f.loss:
            injected['loss'] += 1
            return
        if f.wrong_version and rng.random() < f.wrong_version:
            injected['wrong_version'] += 1
            data = proto.encode(status, version=proto.PROTOCOL_VERSION + 1)
        elif f.bad_crc and rng.random() < f.bad_crc:
            injected['bad_crc'] += 1
            # in the payload (jimi_v1: between header and CRC), anywhere for another codec
            head, tail = (proto.HEADER_SIZE, 4) if self.codec is JIMI_V1 else (0, 0)
            index = head + rng.randrange(len(data) - head - tail)
            data = data[:index] + bytes([data[index] ^ 0xFF]) + data[index + 1 :]
        elif f.truncate and rng.random() < f.truncate:
            injected['truncate'] += 1
            data = data[: rng.randrange(len(data))]
        out = [data]
        if f.duplicate and rng.random() < f.duplicate:
            injected['duplicate'] += 1
            out.append(data)
        if self._held is not None:
            out.append(self._held)
            self._held = None
        elif f.reorder and rng.random() < f.reorder:
            injected['reorder'] += 1
            self._held = out.pop(0)
        for datagram in out:
            try:
                self.sock.sendto(datagram, host)
                self.counters.status_sent += 1
            except OSError:
                pass  # host socket gone: UDP semantics


@dataclass
class BoardFleet:
    """Several emulated boards started and stopped together (tests, bench)."""

    boards: list[EmulatedBoard] = field(default_factory=list)

    def __enter__(self) -> BoardFleet:
        for board in self.boards:
            board.start()
        return self

    def __exit__(self, *exc: object) -> None:
        for board in self.boards:
            board.stop()

    @contextmanager
    def serving(self, period: float = 1e-3) -> Iterator[None]:
        """Poll paced boards (no threads of their own) from a helper thread meanwhile.

        For the discovery and session set-up a host does while it blocks (DriverCore.open);
        after it the caller paces the boards itself. period [s] between polls.
        """
        stop = threading.Event()

        def serve() -> None:
            while not stop.is_set():
                for board in self.boards:
                    board.poll()
                time.sleep(period)

        thread = threading.Thread(target=serve, name='paced-boards', daemon=True)
        thread.start()
        try:
            yield
        finally:
            stop.set()
            thread.join(timeout=5.0)


def main(argv: list[str] | None = None) -> None:
    """Run emulated boards in their own process (tests, bench): `--board ID:PORT` per board.

    After `--duration` seconds (counted from the moment every board has a session) the boards
    go silent, and their counters are written as JSON to `--json-out` (or stdout).
    """
    import argparse
    import json
    import sys

    parser = argparse.ArgumentParser(description=main.__doc__)
    parser.add_argument('--board', action='append', required=True, help='ID:PORT')
    parser.add_argument('--host', default='127.0.0.1', help='bind address')
    parser.add_argument('--duration', type=float, default=10.0, help='[s]')
    parser.add_argument('--json-out', default='', help='counters file ("" = stdout)')
    parser.add_argument('--session-wait', type=float, default=120.0, help='[s] for a host')
    args = parser.parse_args(argv)
    boards = []
    for spec in args.board:
        board_id, _, port = spec.partition(':')
        boards.append(EmulatedBoard(int(board_id), bind=(args.host, int(port))))
    with BoardFleet(boards):
        end = time.monotonic() + args.session_wait
        while time.monotonic() < end and not all(b.session_open for b in boards):
            time.sleep(0.01)
        time.sleep(args.duration)
        for board in boards:
            board.faults.silent = True
        time.sleep(0.3)
        report = {
            str(b.board_id): {
                'status_sent': b.counters.status_sent,
                'status_generated': b.counters.status_generated,
                'deadline_skips': b.counters.deadline_skips,
                'sessions_opened': b.counters.sessions_opened,
                'sessions_timed_out': b.counters.sessions_timed_out,
                'commands_received': len(b.received(proto.Command)),
            }
            for b in boards
        }
    text = json.dumps(report)
    if args.json_out:
        with open(args.json_out, 'w') as out:
            out.write(text)
    else:
        sys.stdout.write(text + '\n')


if __name__ == '__main__':
    main()
