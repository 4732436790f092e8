"""The motor-board driver without ROS: sockets, sessions, conversion to SI, safety, commands.

`DriverCore` is the facade the node (and the tests) use; it owns its parts and calls them:
`BoardSocket` / `ReceiveLoop` (board_io: the UDP socket and the I/O thread), `Sessions`
(discovery, sessions, heartbeats, the routing of every datagram), status_samples (a STATUS to
an SI `BoardSample`), `CommandArbiter` (the safety layer's decision, sent as a COMMAND) and
`Routines` (calibration, direction check). All share one `BoardLink` per board and one lock.

For each STATUS from a known board the I/O thread classifies the sequence number, converts the
raw counts to SI, asks the board's `SafetyLayer` what may be sent and sends that COMMAND at
once (so every safety decision reaches the board within one status period), then hands the
sample to `on_sample` (the node publishes it). E-stop and disarm are sent immediately from
the caller's thread as well.

Nothing is dropped silently: every datagram that is not used is counted by cause (decode
reason, unknown sender, foreign session, duplicate, late) and reported by `reports()`.
Time: `clock()` is the node clock [s] (command ages, stamps); link statistics use
`time.monotonic()` because they describe the wire, not the robot.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
import threading
import time
from typing import Any

from jimi_description.params import RobotParams
from jimi_driver.board_io import BoardSocket, ReceiveLoop
from jimi_driver.board_link import (
    BoardLink,
    BoardReport,
    BoardSample,
    DiagnosticLevel,
    fault_names,
    make_links,
)
from jimi_driver.board_reports import link_report, socket_report
from jimi_driver.calibration import CalibrationSettings
from jimi_driver.command_arbiter import CommandArbiter
from jimi_driver.core_state import CoreState
from jimi_driver.direction_check import DirectionCheckSettings, DirectionReport
from jimi_driver.errors import HardwareError, SessionError
from jimi_driver.limit_sweep import SweepResult, SweepSettings
from jimi_driver.routines import Routines
from jimi_driver.sessions import Sessions
from jimi_driver.settings import DriverSettings, settings_from_parameters
from jimi_driver.status_samples import accept_status, clock_pair, convert_status
from jimi_hardware import protocol as proto
from jimi_hardware.board_config import BoardConfig, Calibration, load_calibrations
from jimi_hardware.codec import load_codec
from jimi_hardware.safety import CommandRequest

__all__ = [  # the facade: callers import these from here
    'BoardLink',
    'BoardReport',
    'BoardSample',
    'DiagnosticLevel',
    'DriverCore',
    'DriverSettings',
    'fault_names',
    'open_core',
    'settings_from_parameters',
]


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
        self.codec = load_codec(settings.codec)  # ConfigError naming the available ones
        self.clock = clock
        self.on_sample = on_sample
        self.calibration_settings = calibration_settings or CalibrationSettings()
        self.publishing = False
        self.links: dict[str, BoardLink] = make_links(boards, robot, settings)
        self.unknown_senders: Counter[str] = Counter()
        self.decode_errors: Counter[str] = Counter()  # from senders not yet bound to a board
        self._lock = threading.RLock()
        self.socket = BoardSocket(self.codec, self.unknown_senders)
        self.state = CoreState(
            self.links, settings, self._lock, self.socket, self.unknown_senders, self.decode_errors
        )
        self.sessions = Sessions(self.state, self.codec)
        self.commands = CommandArbiter(self.state)
        self.routines = Routines(self.state)
        self.routines.install_calibrations(calibrations or {})
        self.receiver = ReceiveLoop(
            self.socket,
            self.sessions.route,
            self._on_status,
            self.sessions.housekeeping,
            self._make_safe,
            io_loop,
        )

    @property
    def settings(self) -> DriverSettings:
        """Driver-wide settings; a replacement reaches every part of the core."""
        return self.state.settings

    @settings.setter
    def settings(self, settings: DriverSettings) -> None:
        self.state.settings = settings

    @property
    def command_source(self) -> Callable[[str, float], CommandRequest | None] | None:
        """Optional pull of a board's latest command (None: commands are set or pushed).

        Called by the I/O thread right before each decision: (name, node time [s]) -> a new
        CommandRequest or None.
        """
        return self.commands.command_source

    @command_source.setter
    def command_source(self, source: Callable[[str, float], CommandRequest | None] | None) -> None:
        self.commands.command_source = source

    @property
    def io_loop(self) -> Any:
        """The shared I/O loop the socket is served on (None: the driver's own thread)."""
        return self.receiver.loop

    @property
    def io_thread_policy(self) -> str:
        """Scheduling of the I/O thread (diagnostics)."""
        return self.receiver.thread_policy

    @property
    def io_error(self) -> str:
        """Why the I/O thread died ('' while it runs)."""
        return self.receiver.error

    # -- lifecycle ---------------------------------------------------------------------------

    @property
    def address(self) -> tuple[str, int]:
        """(ip, port) the driver socket is bound to."""
        return self.socket.address

    def open(self) -> None:
        """Bind, discover and open one session per board; start the I/O thread.

        Raises SessionError naming the boards that did not answer within configure_timeout.
        """
        s = self.settings
        self.receiver.open(s.host_address, s.host_port)
        deadline = time.monotonic() + s.configure_timeout
        while time.monotonic() < deadline:
            if self.sessions.all_open():
                break
            self.sessions.retry(time.monotonic(), force=True)
            end = min(deadline, time.monotonic() + s.retry_period)
            while time.monotonic() < end and not self.sessions.all_open():
                self.receiver.receive_once()
        missing = [n for n, link in self.links.items() if not link.session_open]
        if missing:
            self.socket.close()
            raise SessionError(
                f'no session with board(s) {missing} within {s.configure_timeout:g} s '
                f'(check address/port in the boards file, or discovery)'
            )
        self.receiver.start(s.realtime_priority)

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
                    self.commands.send_safe(link)
                    self.socket.send(link, proto.SessionEnd(link.config.board_id, link.session_id))
                link.session_open = False
        self.receiver.stop()

    # -- operator / controller inputs (any thread) -------------------------------------------

    def set_command(self, name: str, command: CommandRequest) -> bool:
        """Store the latest command of a board; False if the name is unknown (counted)."""
        return self.commands.set_command(name, command)

    def push_command(self, name: str, command: CommandRequest, node_now: float) -> bool:
        """Store a board's latest command and send it now; False if the name is unknown.

        The command goes through the safety layer on the latest STATUS (an unknown name is
        counted). For command_push (the node calls it only then): its COMMAND names the STATUS the
        command answers.
        """
        return self.commands.push_command(name, command, node_now)

    def set_estop(self, active: bool) -> None:
        """E-stop every board; the safe output is sent immediately, not at the next STATUS."""
        self.commands.set_estop(active)

    def arm(self, enable: bool) -> tuple[bool, str]:
        """Arm or disarm every board; disarm sends the safe output at once."""
        return self.commands.arm(enable)

    # -- calibration -------------------------------------------------------------------------

    def start_calibration(self, names: list[str]) -> list[str]:
        """Start the routine on the named boards ([] = all); returns the names started.

        Refused (SessionError / ConfigError) when e-stopped, armed, or a name is unknown.
        """
        return self.routines.start_calibration(names, self.calibration_settings)

    def check_directions(
        self, names: list[str], timeout: float, settings: DirectionCheckSettings | None = None
    ) -> dict[str, DirectionReport]:
        """Move each named motor ([] = all) a little and report its encoder signs.

        Same preconditions as the calibration (disarmed, no e-stop, session open); the boards
        run one after the other, so only one joint moves at a time.
        """
        return self.routines.check_directions(names, timeout, settings)

    def sweep_limits(
        self, names: list[str], timeout: float, settings: SweepSettings | None = None
    ) -> dict[str, SweepResult]:
        """Drive each named joint ([] = all) to both its stops, one after the other.

        Preconditions of the calibration, and calibrated; the stops per joint.
        """
        return self.routines.sweep_limits(names, timeout, settings)

    def install_calibrations(self, calibrations: dict[str, Calibration]) -> list[str]:
        """Use these calibrations (a file's); returns the boards they apply to.

        An entry for an unknown board, or one whose board_id differs from the boards file's, is
        not used (a calibration file of another robot).
        """
        return self.routines.install_calibrations(calibrations)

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
        return self.routines.wait_calibration(names, timeout)

    # -- the I/O thread ----------------------------------------------------------------------

    def _on_status(self, link: BoardLink, st: proto.Status, received: float) -> None:
        """Convert a board's STATUS, answer it with a COMMAND, then hand the sample over."""
        if not accept_status(link, st, received):
            return
        node_now, mono_now = clock_pair(self.clock)  # one read per packet (stamp, command age)
        sample, rotor_raw, hypo_raw = convert_status(
            link, st, received, node_now, mono_now, self.settings.stamp_board_time
        )
        with self._lock:
            self.commands.answer(link, sample, rotor_raw, hypo_raw, node_now)
            link.last = sample  # under the lock: push_command decides on the newest sample
        if self.publishing and self.on_sample is not None:
            self.on_sample(sample)
            link.published += 1
            link.latency.add(time.monotonic() - received)
        else:
            link.unpublished += 1  # node not active (yet): counted, commands still sent

    def _make_safe(self) -> None:
        """The I/O thread failed: every board is sent its safe output."""
        for link in self.links.values():
            self.commands.send_safe(link)

    # -- reporting ---------------------------------------------------------------------------

    def reports(self) -> list[BoardReport]:
        """One diagnostics report per board, plus one for the socket (unknown senders)."""
        now = time.monotonic()
        out = [link_report(name, link, now) for name, link in self.links.items()]
        address = '' if self.socket.sock is None else f'{self.address[0]}:{self.address[1]}'
        out.append(
            socket_report(
                address,
                self.unknown_senders,
                self.decode_errors,
                self.io_thread_policy,
                self.io_error,
            )
        )
        return out


def open_core(
    boards: dict[str, BoardConfig],
    robot: RobotParams,
    settings: DriverSettings,
    calibration_file: str,
    **kwargs: Any,
) -> DriverCore:
    """A `DriverCore` (kwargs: its keywords) with its sessions open and calibrations installed.

    The calibration file is read once the boards answer: an emulator writes the calibration of
    its emulated encoders before its boards come up (jimi_sim board_emulator,
    calibration_file). A file that cannot be read closes the core again (HardwareError).
    """
    core = DriverCore(boards, robot, settings, **kwargs)
    core.open()
    try:
        core.install_calibrations(load_calibrations(calibration_file))
    except HardwareError:
        core.close()
        raise
    return core
