"""The motor-board driver without ROS: sockets, sessions, conversion to SI, safety, commands.

`DriverCore` owns one UDP socket and one I/O thread. For each STATUS from a known board it:
classifies the sequence number (link_stats), converts the raw counts to SI with the board's
encoder directions, calibration and the HypoSEA gearing (4.31) and spring (4.4), asks the
board's `SafetyLayer` what may be sent and sends that COMMAND at once (so every safety decision
reaches the board within one status period), then hands the sample to `on_sample` (the node
publishes it). E-stop and disarm are sent immediately from the caller's thread as well.

Nothing is dropped silently: every datagram that is not used is counted by cause (decode
reason, unknown sender, foreign session, duplicate, late) and reported by `reports()`.
Time: `clock()` is the node clock [s] (command ages, stamps); link statistics use
`time.monotonic()` because they describe the wire, not the robot.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
import math
import os
import random
import socket
import threading
import time
from typing import Any

from jimi_description.params import RobotParams
from jimi_driver.board_link import (
    BoardLink,
    BoardReport,
    BoardSample,
    DiagnosticLevel,
    fault_names,
)
from jimi_driver.board_reports import link_report
from jimi_driver.calibration import CalibrationRoutine, CalibrationSettings
from jimi_driver.direction_check import DirectionCheck, DirectionCheckSettings, DirectionReport
from jimi_driver.errors import CalibrationError, ConfigError, DecodeError, SessionError
from jimi_driver.link_stats import Arrival
from jimi_driver.settings import DriverSettings, settings_from_parameters
from jimi_driver.udp_queue import take_queued
from jimi_hardware import protocol as proto
from jimi_hardware.board_config import BoardConfig, Calibration
from jimi_hardware.codec import load_codec
from jimi_hardware.safety import CommandRequest, Feedback, SafetyLayer, SafetyLimits

__all__ = [  # the facade: callers import these from here
    'BoardLink',
    'BoardReport',
    'BoardSample',
    'DiagnosticLevel',
    'DriverCore',
    'DriverSettings',
    'fault_names',
    'settings_from_parameters',
]

TWO_PI = 2.0 * math.pi


DRAIN_MAX = 64  # datagrams taken from the socket at once when the host fell behind [-]
HOUSEKEEPING_PERIOD = 0.005  # silence, heartbeat and session duties on a shared I/O loop [s]
MAX_BACKLOG_US = 5000  # STATUS older than this behind its board's newest is skipped [us]
CLOCK_PAIR_TOLERANCE = 5e-5  # node and monotonic clock read this close count as one instant [s]


class DriverCore:
    """Sessions with every configured board, and the 1 kHz status/command loop."""

    def __init__(
        self,
        boards: dict[str, BoardConfig],
        robot: RobotParams,
        settings: DriverSettings,
        calibrations: dict[str, Calibration] | None = None,
        clock: Callable[[], float] = time.monotonic,
        on_sample: Callable[[BoardSample], None] | None = None,
        calibration_settings: CalibrationSettings | None = None,
        io_loop: Any = None,
    ) -> None:
        """Validate the configuration against the robot description; open nothing yet.

        io_loop: a composed process's jimi_common.io_loop.IoLoop to serve the socket on
        (None: a thread of the driver's own).
        """
        self.settings = settings
        self.codec = load_codec(settings.codec)  # ConfigError naming the available ones
        self.io_loop = io_loop
        self._housekeeping_duty: Any = None
        self.clock = clock
        self.on_sample = on_sample
        self.calibration_settings = calibration_settings or CalibrationSettings()
        self.publishing = False
        self.links: dict[str, BoardLink] = {}
        calibrations = calibrations or {}
        for name, cfg in boards.items():
            if cfg.actuator not in robot.actuators:
                raise ConfigError(
                    f'boards.{name}.actuator = {cfg.actuator!r}: not in the robot description '
                    f'(allowed: {sorted(robot.actuators)})'
                )
            act = robot.actuators[cfg.actuator]
            limits = SafetyLimits(
                max_current=cfg.max_current,
                max_duty=cfg.max_duty,
                max_voltage=cfg.max_voltage,
                overvoltage=settings.overvoltage,
                overvoltage_hysteresis=settings.overvoltage_hysteresis,
                joint_min=cfg.joint_min,
                joint_max=cfg.joint_max,
                wiring_limit=cfg.wiring_limit,
                command_timeout=settings.command_timeout,
                rotor_direction=cfg.rotor_direction,
                clamp=settings.limit_policy == 'clamp',
            )
            link = BoardLink(cfg, act, SafetyLayer(limits, settings.allow_uncalibrated))
            self.links[name] = link
        self._by_id = {link.config.board_id: link for link in self.links.values()}
        self._by_addr: dict[tuple[str, int], BoardLink] = {}
        self.unknown_senders: Counter[str] = Counter()
        self.decode_errors: Counter[str] = Counter()  # from senders not yet bound to a board
        self._lock = threading.RLock()
        self.install_calibrations(calibrations)
        self._sock: socket.socket | None = None
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._rng = random.Random()
        self._last_heartbeat = 0.0
        self._last_retry = 0.0
        self.io_thread_policy = 'normal'  # scheduling of the I/O thread (diagnostics)
        self.io_error = ''  # why the I/O thread died ('' while it runs)
        # Optional pull of the latest command of a board, called by the I/O thread right before
        # each decision: (name, node time [s]) -> a new CommandRequest or None.
        self.command_source: Callable[[str, float], CommandRequest | None] | None = None

    # -- lifecycle ---------------------------------------------------------------------------

    @property
    def address(self) -> tuple[str, int]:
        """(ip, port) the driver socket is bound to."""
        if self._sock is None:
            raise SessionError('driver socket is not open (call open() first)')
        host, port = self._sock.getsockname()[:2]
        return str(host), int(port)

    def open(self) -> None:
        """Bind, discover and open one session per board; start the I/O thread.

        Raises SessionError naming the boards that did not answer within configure_timeout.
        """
        s = self.settings
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_BROADCAST, 1)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 21)
        try:
            sock.bind((s.host_address, s.host_port))
        except OSError as exc:
            sock.close()
            raise SessionError(
                f'cannot bind {s.host_address}:{s.host_port}: {exc.strerror}'
            ) from None
        sock.settimeout(0.02)
        self._sock = sock
        self._stop.clear()
        deadline = time.monotonic() + s.configure_timeout
        while time.monotonic() < deadline:
            if all(link.session_open for link in self.links.values()):
                break
            self._retry_sessions(time.monotonic(), force=True)
            end = min(deadline, time.monotonic() + s.retry_period)
            while time.monotonic() < end and not all(
                link.session_open for link in self.links.values()
            ):
                self._receive_once()
        missing = [n for n, link in self.links.items() if not link.session_open]
        if missing:
            self._close_socket()
            raise SessionError(
                f'no session with board(s) {missing} within {s.configure_timeout:g} s '
                f'(check address/port in the boards file, or discovery)'
            )
        if self.io_loop is not None:
            self.io_loop.request_priority(s.realtime_priority)
            self.io_loop.add_reader(sock, self._receive_once, self._on_io_error)
            self._housekeeping_duty = self.io_loop.add_periodic(
                HOUSEKEEPING_PERIOD, self._housekeeping
            )
            self.io_thread_policy = f'the container I/O loop ({self.io_loop.name})'
            return
        self._thread = threading.Thread(target=self._run, name='motor-board-io', daemon=True)
        self._thread.start()

    def _on_io_error(self, exc: BaseException) -> None:
        """The shared I/O loop's report of a failure in this driver's handler: made safe."""
        self.io_error = f'{type(exc).__name__}: {exc}'
        for link in self.links.values():
            self._send_safe(link)

    def activate(self) -> None:
        """Start handing samples to on_sample."""
        self.publishing = True

    def deactivate(self) -> None:
        """Stop publishing, disarm every board and send the safe output now."""
        self.publishing = False
        self.arm(False)

    def close(self) -> None:
        """SESSION_END to every board, stop the thread, release the socket."""
        self.publishing = False
        with self._lock:
            for link in self.links.values():
                link.safety.arm(False, link.calibrated)
                if link.session_open:
                    self._send_safe(link)
                    self._send(link, proto.SessionEnd(link.config.board_id, link.session_id))
                link.session_open = False
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
            self._thread = None
        if self.io_loop is not None and self._sock is not None:
            self.io_loop.remove_reader(self._sock)
        if self.io_loop is not None and self._housekeeping_duty is not None:
            self.io_loop.remove_periodic(self._housekeeping_duty)
            self._housekeeping_duty = None
        self._close_socket()

    def _close_socket(self) -> None:
        if self._sock is not None:
            self._sock.close()
            self._sock = None

    # -- operator / controller inputs (any thread) -------------------------------------------

    def set_command(self, name: str, command: CommandRequest) -> bool:
        """Store the latest command of a board; False if the name is unknown (counted)."""
        link = self.links.get(name)
        if link is None:
            self.unknown_senders[f'command for unknown actuator {name!r}'] += 1
            return False
        link.command = command
        link.commands_received += 1
        return True

    def push_command(self, name: str, command: CommandRequest, node_now: float) -> bool:
        """Store a board's latest command and send it now; False if the name is unknown.

        The command goes through the safety layer on the latest STATUS (an unknown name is
        counted). For command_push (the node calls it only then): its COMMAND names the STATUS the
        command answers.
        """
        link = self.links.get(name)
        if link is None:
            self.unknown_senders[f'command for unknown actuator {name!r}'] += 1
            return False
        with self._lock:
            link.command = command
            link.commands_received += 1
            routine = link.routine
            calibrating = routine is not None and not routine.finished
            if link.last is not None and link.session_open and not calibrating:
                self._decide_and_send(link, link.last, node_now)
                link.pushed = True
        return True

    def set_estop(self, active: bool) -> None:
        """E-stop every board; the safe output is sent immediately, not at the next STATUS."""
        with self._lock:
            for link in self.links.values():
                link.safety.set_estop(active)
                if active:
                    if link.routine is not None:
                        link.routine.fail('e-stop during calibration')
                    self._send_safe(link)

    def arm(self, enable: bool) -> tuple[bool, str]:
        """Arm or disarm every board; disarm sends the safe output at once."""
        with self._lock:
            messages = []
            ok = True
            for name, link in self.links.items():
                success, message = link.safety.arm(enable, link.calibrated)
                ok &= success
                messages.append(f'{name}: {message}')
                if not enable:
                    self._send_safe(link)
            if enable and not ok:  # all or nothing: never leave one joint armed alone
                for link in self.links.values():
                    link.safety.arm(False, link.calibrated)
            return ok, '; '.join(messages)

    # -- calibration -------------------------------------------------------------------------

    def start_calibration(self, names: list[str]) -> list[str]:
        """Start the routine on the named boards ([] = all); returns the names started.

        Refused (SessionError / ConfigError) when e-stopped, armed, or a name is unknown.
        """
        with self._lock:
            targets = self._routine_targets('calibrate', names)
            for name in targets:
                link = self.links[name]
                cfg = link.config
                link.routine_done.clear()
                link.routine = CalibrationRoutine(
                    link.actuator.G_er,
                    link.actuator.G_je,
                    cfg.reference_angle,
                    cfg.reference_direction,
                    cfg.rotor_direction,
                    self.calibration_settings,
                )
            return targets

    def _routine_targets(self, verb: str, names: list[str]) -> list[str]:
        """The boards a duty routine runs on ([] = all), the lock held.

        Refused: ConfigError for an unknown name, SessionError for an e-stopped, armed,
        unconnected or busy board.
        """
        targets = names or list(self.links)
        unknown = [n for n in targets if n not in self.links]
        if unknown:
            raise ConfigError(f'{verb}: unknown actuator(s) {unknown}; known {list(self.links)}')
        for name in targets:
            link = self.links[name]
            if link.safety.estop:
                raise SessionError(f'{verb} {name}: refused, e-stop is active')
            if link.safety.armed:
                raise SessionError(f'{verb} {name}: refused, disarm first')
            if not link.session_open:
                raise SessionError(f'{verb} {name}: no session with the board')
            if link.routine is not None and not link.routine.finished:
                raise SessionError(f'{verb} {name}: refused, a routine is running')
        return targets

    def check_directions(
        self, names: list[str], timeout: float, settings: DirectionCheckSettings | None = None
    ) -> dict[str, DirectionReport]:
        """Move each named motor ([] = all) a little and report its encoder signs.

        Same preconditions as the calibration (disarmed, no e-stop, session open); the boards
        run one after the other, so only one joint moves at a time.
        """
        with self._lock:
            targets = self._routine_targets('check_directions', names)
        reports = {}
        for name in targets:
            link = self.links[name]
            with self._lock:
                link.routine_done.clear()
                check = DirectionCheck(link.config.rotor_direction, settings)
                link.routine = check
            if not link.routine_done.wait(timeout):
                check.fail(f'no result within {timeout:g} s')
            with self._lock:
                link.routine = None
            if check.result is None:
                raise CalibrationError(f'check_directions {name}: {check.error or "no result"}')
            reports[name] = check.result
        return reports

    def install_calibrations(self, calibrations: dict[str, Calibration]) -> list[str]:
        """Use these calibrations (a file's); returns the boards they apply to.

        An entry for an unknown board, or one whose board_id differs from the boards file's, is
        not used (a calibration file of another robot).
        """
        installed = []
        with self._lock:
            for name, cal in calibrations.items():
                link = self.links.get(name)
                if link is not None and cal.board_id == link.config.board_id:
                    link.calibration = cal
                    installed.append(name)
        return installed

    def calibrate(
        self, names: list[str], timeout: float
    ) -> tuple[list[str], dict[str, Calibration]]:
        """Run the routine on the named boards ([] = all) and wait; (names, calibrations)."""
        started = self.start_calibration(names)
        return started, self.wait_calibration(started, timeout)

    def wait_calibration(self, names: list[str], timeout: float) -> dict[str, Calibration]:
        """Block until the routines finish; install and return the calibrations.

        Raises CalibrationError (from the routine) for the first board that failed.
        """
        deadline = time.monotonic() + timeout
        for name in names:
            link = self.links[name]
            if not link.routine_done.wait(max(0.0, deadline - time.monotonic())):
                if link.routine is not None:
                    link.routine.fail(f'no result within {timeout:g} s')
        results: dict[str, Calibration] = {}
        with self._lock:
            for name in names:
                link = self.links[name]
                routine = link.routine
                link.routine = None
                if not isinstance(routine, CalibrationRoutine):
                    continue
                routine.raise_if_failed()
                if routine.result is None:
                    routine.fail('finished without a result')
                    routine.raise_if_failed()
                assert routine.result is not None
                cal = Calibration(
                    board_id=link.config.board_id,
                    spring_zero=routine.result.spring_zero,
                    joint_offset=routine.result.joint_offset,
                    board_time=routine.result.board_time,
                    created=time.time(),
                )
                link.calibration = cal
                results[name] = cal
        return results

    # -- sending -----------------------------------------------------------------------------

    def _send(self, link: BoardLink, packet: proto.Packet) -> None:
        if self._sock is None or link.address is None:
            return
        try:
            self._sock.sendto(self.codec.encode(packet), link.address)
        except OSError as exc:  # network down: counted, the watchdogs make the board safe
            link.drops[f'send error: {exc.strerror}'] += 1

    def _send_command(
        self,
        link: BoardLink,
        mode: int,
        setpoint: float,
        limits: tuple[float, float, float],
        status_sequence: int = 0,
    ) -> None:
        link.command_sequence = (link.command_sequence + 1) & 0xFFFFFFFF
        max_current, max_duty, max_voltage = limits
        self._send(
            link,
            proto.Command(
                link.config.board_id,
                link.session_id,
                link.command_sequence,
                mode,
                setpoint,
                max_current,
                max_duty,
                max_voltage,
                status_sequence,
            ),
        )
        link.commands_sent += 1

    def _send_safe(self, link: BoardLink) -> None:
        if link.session_open:
            cfg = link.config
            self._send_command(
                link, proto.Mode.DISABLED, 0.0, (cfg.max_current, cfg.max_duty, cfg.max_voltage)
            )
            link.safe_outputs += 1

    def _retry_sessions(self, now: float, force: bool = False) -> None:
        if not force and now - self._last_retry < self.settings.retry_period:
            return
        self._last_retry = now
        for link in self.links.values():
            if link.session_open:
                continue
            cfg = link.config
            if link.announce is None or link.address is None:
                target = (cfg.address or self.settings.discovery_address, cfg.port)
                self._send_raw(proto.Discover(self._rng.getrandbits(32), cfg.board_id), target)
            else:
                if link.session_id == 0:
                    link.session_id = self._rng.randrange(1, 1 << 32)
                start = proto.SessionStart(
                    cfg.board_id,
                    link.session_id,
                    cfg.status_rate_hz,
                    cfg.board_command_timeout_ms,
                    cfg.max_current,
                    cfg.max_duty,
                    cfg.max_voltage,
                    self.settings.overvoltage,
                    cfg.session_timeout_ms,
                )
                self._send(link, start)

    def _send_raw(self, packet: proto.Packet, target: tuple[str, int]) -> None:
        if self._sock is None:
            return
        try:
            self._sock.sendto(self.codec.encode(packet), target)
        except OSError as exc:
            self.unknown_senders[f'send to {target[0]}:{target[1]}: {exc.strerror}'] += 1

    # -- receiving ---------------------------------------------------------------------------

    def _run(self) -> None:
        priority = self.settings.realtime_priority
        if priority > 0:
            try:  # this thread only: the 1 kHz path must not wait behind the rest of the host
                os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
                self.io_thread_policy = f'SCHED_FIFO {priority}'
            except (PermissionError, OSError) as exc:
                self.io_thread_policy = f'normal (SCHED_FIFO {priority} refused: {exc.strerror})'
        try:
            while not self._stop.is_set():
                self._receive_once()
                self._housekeeping(time.monotonic())
        except BaseException as exc:  # not hidden: made safe, reported, re-raised
            self.io_error = f'{type(exc).__name__}: {exc}'
            for link in self.links.values():
                self._send_safe(link)
            raise

    def _housekeeping(self, now: float) -> None:
        s = self.settings
        with self._lock:
            for link in self.links.values():
                silent_for = now - link.last_status
                if link.session_open and not link.silent and silent_for > s.silence_timeout:
                    link.silent = True
                    link.silences += 1
                    self._note_fault(
                        link, proto.Fault.COMMS, f'silent for > {s.silence_timeout:g} s'
                    )
                if link.session_open and silent_for > s.resession_timeout:
                    link.session_open = False  # re-open (board may have closed or rebooted)
                    link.drops['session re-opened after silence'] += 1
                    if link.routine is not None:
                        link.routine.fail('session lost during calibration')
                        link.routine_done.set()
            if now - self._last_heartbeat >= s.heartbeat_period:
                self._last_heartbeat = now
                for link in self.links.values():
                    if link.session_open:
                        link.heartbeat_sequence = (link.heartbeat_sequence + 1) & 0xFFFFFFFF
                        self._send(
                            link,
                            proto.Heartbeat(
                                link.config.board_id,
                                link.session_id,
                                link.heartbeat_sequence,
                                int(now * 1e6),
                            ),
                        )
            self._retry_sessions(now)

    def _receive_once(self) -> None:
        sock = self._sock
        if sock is None:
            return
        try:
            data, sender = sock.recvfrom(self.codec.max_packet_size)
        except TimeoutError:
            return
        except OSError:  # ICMP errors surface here on some stacks; the socket stays usable
            return
        # When the host falls behind, packets queue in the socket: take all that are there and
        # drop each board's STATUS older than MAX_BACKLOG behind its newest (counted
        # 'superseded'), so the loop catches up at once instead of running on seconds-old
        # states; a burst of a few periods (scheduling jitter) is still handled whole.
        first = (data, sender, time.monotonic())
        arrived = take_queued(sock, first, DRAIN_MAX, self.codec.max_packet_size)
        statuses = []
        newest: dict[str, int] = {}  # board -> newest board time in this batch [us]
        for data, sender, received in arrived:
            status = self._handle(data, (str(sender[0]), int(sender[1])), received)
            if status is not None:
                statuses.append(status)
                name, t = status[0].config.name, status[1].board_time_us
                newest[name] = max(newest.get(name, t), t)
        for link, packet, received in statuses:
            if newest[link.config.name] - packet.board_time_us > MAX_BACKLOG_US:
                arrival = link.seq.classify(packet.sequence)  # received: not a lost packet
                # a duplicate or stale one stays counted as such; a fresh one as superseded
                link.drops['superseded (host behind)' if arrival.publish else arrival.value] += 1
                continue
            self._on_status(link, packet, received)

    def _handle(
        self, data: bytes, sender: tuple[str, int], received: float
    ) -> tuple[BoardLink, proto.Status, float] | None:
        """Decode one datagram and act on it; a board's STATUS is returned, not acted on."""
        link = self._by_addr.get(sender)
        try:
            packet = self.codec.decode(data)
        except DecodeError as err:
            if link is not None:
                link.drops[err.reason] += 1
            elif self._expected_sender(sender):
                self.decode_errors[err.reason] += 1
            else:
                self.unknown_senders[sender[0]] += 1
            return None
        if isinstance(packet, proto.Status):
            if link is None:
                self.unknown_senders[sender[0]] += 1
                return None
            return link, packet, received
        if isinstance(packet, proto.Announce):
            self._on_announce(packet, sender)
        elif isinstance(packet, proto.SessionAck):
            self._on_ack(packet, sender)
        elif link is None:
            self.unknown_senders[sender[0]] += 1
        elif not isinstance(packet, proto.Heartbeat):
            link.drops[f'unexpected {type(packet).__name__}'] += 1
        return None

    def _expected_sender(self, sender: tuple[str, int]) -> bool:
        return any(
            (link.config.address or '') in ('', sender[0]) and link.config.port == sender[1]
            for link in self.links.values()
        )

    def _on_announce(self, packet: proto.Announce, sender: tuple[str, int]) -> None:
        link = self._by_id.get(packet.board_id)
        if link is None:
            self.unknown_senders[f'announce of unknown board {packet.board_id}'] += 1
            return
        cfg = link.config
        if cfg.address and cfg.address != sender[0]:
            self.unknown_senders[f'board {packet.board_id} announced from {sender[0]}'] += 1
            return
        if packet.rotor_counts_per_rev != cfg.counts_per_rev:
            link.drops['announce: encoder resolution mismatch'] += 1
            self._note_fault(
                link,
                proto.Fault.ENCODER,
                f'board reports {packet.rotor_counts_per_rev} counts/rev, configured '
                f'{cfg.counts_per_rev}',
            )
            return
        with self._lock:
            if link.address is not None and link.address != sender:
                self._by_addr.pop(link.address, None)
            link.address = sender
            link.announce = packet
            self._by_addr[sender] = link

    def _on_ack(self, packet: proto.SessionAck, sender: tuple[str, int]) -> None:
        link = self._by_addr.get(sender)
        if link is None or packet.board_id != link.config.board_id:
            self.unknown_senders[sender[0]] += 1
            return
        if packet.session_id != link.session_id:
            link.drops['ack of another session'] += 1
            return
        if packet.status != proto.AckStatus.OK:
            link.drops[f'session refused: {proto.AckStatus(packet.status).name}'] += 1
            self._note_fault(link, proto.Fault.COMMS, f'session refused ({packet.status})')
            return
        with self._lock:
            if not link.session_open:
                link.session_open = True
                link.sessions_opened += 1
                link.seq.reset()
                link.clock.reset()
                link.last_status = time.monotonic()
                link.silent = True

    def _note_fault(self, link: BoardLink, bits: int, text: str) -> None:
        """Record a fault event (a change of the fault word; DISARMED alone is a state)."""
        link.last_fault_flags = bits
        if bits & ~proto.Fault.DISARMED:
            link.last_fault = f'{fault_names(bits)}: {text}'
            link.fault_history.append(link.last_fault)

    def _on_status(self, link: BoardLink, st: proto.Status, received: float) -> None:
        if st.board_id != link.config.board_id:
            link.drops['board id mismatch'] += 1
            return
        if not link.session_open or st.session_id != link.session_id:
            link.drops['foreign session'] += 1
            return
        arrival = link.seq.classify(st.sequence)
        if not arrival.publish:
            link.drops[arrival.value] += 1
            return
        if arrival is Arrival.RESTART:
            link.clock.reset()
        link.last_status = received
        link.rate.tick(received)
        link.silent = False
        node_now, mono_now = self._clocks()  # one read per packet (stamp and command age)
        sample, rotor_raw, hypo_raw = self._convert(link, st, received, node_now, mono_now)
        with self._lock:
            self._command(link, sample, rotor_raw, hypo_raw, node_now)
            link.last = sample  # under the lock: push_command decides on the newest sample
        if self.publishing and self.on_sample is not None:
            self.on_sample(sample)
            link.published += 1
            link.latency.add(time.monotonic() - received)
        else:
            link.unpublished += 1  # node not active (yet): counted, commands still sent

    def _clocks(self) -> tuple[float, float]:
        """(node clock, monotonic clock) at one instant [s].

        Read as a tight pair, again when a thread switch fell between the reads: the sample
        stamp maps monotonic time onto the node clock with them, and a pair read a GIL wait
        apart put stamps milliseconds back (the estimators then reject them).
        """
        for _ in range(3):
            before = time.monotonic()
            node_now = self.clock()
            after = time.monotonic()
            if after - before < CLOCK_PAIR_TOLERANCE:
                break
        return node_now, 0.5 * (before + after)

    def _convert(
        self,
        link: BoardLink,
        st: proto.Status,
        received: float,
        node_now: float,
        mono_now: float,
    ) -> tuple[BoardSample, float, float]:
        """The SI sample, and the raw rotor / hypocycloid angles [rad] (directions applied)."""
        cfg, act = link.config, link.actuator
        scale = TWO_PI / cfg.counts_per_rev
        rotor_raw = cfg.rotor_direction * st.rotor_count * scale
        hypo_raw = cfg.hypo_direction * st.hypo_count * scale
        board_time = st.board_time_us * 1e-6
        cal = link.calibration
        if cal is not None and board_time < cal.board_time:
            # The board clock went back: it rebooted since the calibration, whose encoder
            # zeros are gone with the incremental counts (8.4.4).
            link.calibration = None
            link.safety.arm(False, False)
            self._note_fault(link, proto.Fault.ENCODER, 'board rebooted: calibration invalid')
            cal = None
        if cal is not None:
            theta_e = hypo_raw - cal.spring_zero
            theta_r = rotor_raw + act.G_er * act.G_je * cal.joint_offset
            # (4.4) in scalar math: jimi_description.hyposea.spring_torque on a float costs
            # ~5 us of numpy overhead at 2 kHz; test_driver_core checks both agree.
            two_r = 2.0 * act.r
            tau_e = (
                act.K_e * two_r * math.sin(theta_e) * (two_r * (1.0 - math.cos(theta_e)) + act.l_p)
            )
        else:
            theta_e = hypo_raw
            theta_r = rotor_raw
            tau_e = math.nan
        theta_j = (theta_r / act.G_er - theta_e) / act.G_je  # (4.31)
        last = link.last
        velocity = math.nan
        if last is not None and board_time > last.board_time:
            velocity = (theta_j - last.joint_angle) / (board_time - last.board_time)
        if self.settings.stamp_board_time:
            stamp = board_time
        else:
            host_sample = link.clock.host_time(board_time, received)
            # board sampling on the node clock; both clocks read at one instant (a monotonic
            # read after a wait for the GIL put stamps milliseconds back)
            stamp = node_now - (mono_now - host_sample)
        rotor_velocity = cfg.rotor_direction * st.rotor_velocity
        sample = BoardSample(
            name=cfg.name,
            board_id=cfg.board_id,
            sequence=st.sequence,
            board_time=board_time,
            stamp=stamp,
            rotor_angle=theta_r,
            rotor_velocity=rotor_velocity,
            spring_deflection=theta_e,
            joint_angle=theta_j,
            joint_velocity=velocity,
            spring_torque=tau_e,
            joint_torque=act.G_je * tau_e,
            motor_current=st.motor_current,
            bus_voltage=st.bus_voltage,
            applied_duty=st.applied_duty,
            applied_voltage=st.applied_duty * st.bus_voltage,
            mode=st.mode,
            armed=st.armed,
            calibrated=cal is not None,
            fault_flags=st.fault_flags,
            received=received,
        )
        return sample, rotor_raw, hypo_raw

    def _command(
        self,
        link: BoardLink,
        sample: BoardSample,
        rotor_raw: float,
        hypo_raw: float,
        node_now: float,
    ) -> None:
        """Decide and send this period's command (called with the lock held)."""
        cfg = link.config
        limits = (cfg.max_current, cfg.max_duty, cfg.max_voltage)
        routine = link.routine
        if routine is not None and not routine.finished:
            if link.safety.estop:
                routine.fail('e-stop during calibration')
            elif sample.bus_voltage > self.settings.overvoltage:
                routine.fail(f'bus over-voltage {sample.bus_voltage:.2f} V during calibration')
            else:
                duty = routine.step(sample.board_time, rotor_raw, hypo_raw, sample.applied_duty)
                if routine.finished:
                    link.routine_done.set()
                self._send_command(link, proto.Mode.DUTY, duty, limits, sample.sequence)
                return
        if routine is not None and routine.finished:  # failed between two samples
            link.routine_done.set()
        if self.command_source is not None:
            pulled = self.command_source(cfg.name, node_now)
            if pulled is not None:
                link.command = pulled
                link.commands_received += 1
        # command_push: when the previous STATUS was answered by a push, the board has its
        # command; this STATUS's answer comes the same way. A safe decision (timeout, fault,
        # e-stop) is sent at once all the same.
        answered, link.pushed = link.pushed and self.settings.command_push, False
        sample.fault_flags |= self._decide_and_send(link, sample, node_now, unless_ok=answered)

    def _decide_and_send(
        self, link: BoardLink, sample: BoardSample, node_now: float, unless_ok: bool = False
    ) -> int:
        """Send the safety decision on the latest command and sample (lock held); its faults.

        `unless_ok`: send only a safe decision (the board already has the command).
        """
        decision = link.safety.decide(
            node_now,
            link.command,
            Feedback(sample.joint_angle, sample.bus_voltage, sample.motor_current),
            time.monotonic(),
        )
        board_faults = sample.fault_flags
        if decision.faults or board_faults:
            bits = decision.faults | board_faults
            if bits != link.last_fault_flags:
                self._note_fault(link, bits, decision.reason or 'reported by the board')
        link.last_reason = decision.reason
        if decision.safe:
            link.safe_outputs += 1
        elif unless_ok:
            return decision.faults
        answers = sample.sequence  # pull: the STATUS whose receipt sent it
        if self.settings.command_push:  # push: the STATUS the controller's command answers
            answers = link.command.status_sequence if link.command is not None else 0
        self._send_command(
            link,
            decision.mode,
            decision.setpoint,
            (decision.max_current, decision.max_duty, decision.max_voltage),
            answers,
        )
        return decision.faults

    # -- reporting ---------------------------------------------------------------------------

    def reports(self) -> list[BoardReport]:
        """One diagnostics report per board, plus one for the socket (unknown senders)."""
        now = time.monotonic()
        out = []
        for name, link in self.links.items():
            out.append(link_report(name, link, now))
        senders = dict(self.unknown_senders)  # copy: the I/O thread writes
        values = {f'unknown sender {k}': str(v) for k, v in sorted(senders.items())}
        values['io_thread'] = self.io_thread_policy
        values['io_error'] = self.io_error
        errors = dict(self.decode_errors)
        values.update({f'decode error {k}': str(v) for k, v in sorted(errors.items())})
        total = sum(senders.values()) + sum(errors.values())
        address = '' if self._sock is None else f'{self.address[0]}:{self.address[1]}'
        level, message = (
            (DiagnosticLevel.WARN, f'{total} datagrams dropped from unknown senders')
            if total
            else (DiagnosticLevel.OK, 'ok')
        )
        if self.io_error:
            level, message = (
                DiagnosticLevel.ERROR,
                f'I/O thread died ({self.io_error}): boards sent zero duty',
            )
        out.append(BoardReport('socket', 0xFFFF, address, level, message, values))
        return out
