"""DriverCore against emulated boards on real loopback UDP sockets (no ROS).

Safety assertions are made on the packets the emulated board received, with causality taken
from the protocol (COMMAND.sequence and COMMAND.status_sequence), so they hold on a loaded
machine: no wall-clock bound is asserted here (those are in bench/driver_latency.py).
"""

from collections.abc import Callable, Iterator
import dataclasses
import itertools
import socket
import time

import pytest

from jimi_description.hyposea import spring_torque
from jimi_description.params import load_robot
from jimi_driver.board_link import DiagnosticLevel
from jimi_driver.driver_core import BoardSample, DriverCore, DriverSettings
from jimi_driver.errors import DecodeError, SessionError
from jimi_hardware import protocol as proto
from jimi_hardware.board_config import Calibration, default_path, load_boards
from jimi_hardware.board_emulator_core import DcMotorPhysics, EmulatedBoard, HardwareLimits
from jimi_hardware.safety import CommandRequest

CONFIG = default_path('boards_sim.yaml')
ROBOT = load_robot('as_built')


def wait_for(predicate: Callable[[], bool], timeout: float = 5.0) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(0.005)
    return predicate()


RIG_SETTINGS = {  # DriverSettings of the test rigs (test_driver_lockstep.py too)
    'host_address': '127.0.0.1',
    'host_port': 0,
    'allow_uncalibrated': True,
    'resession_timeout': 5.0,  # a loaded 2-core machine can stall a process for > 1 s
}


class Rig:
    """Two emulated boards (hip id 1, knee id 2) and a driver core on loopback."""

    def __init__(
        self, settings: dict | None = None, calibrations: dict | None = None, **board_kwargs
    ) -> None:
        self.physics = {
            'hip': board_kwargs.pop('hip_physics', DcMotorPhysics()),
            'knee': board_kwargs.pop('knee_physics', DcMotorPhysics()),
        }
        self.boards = {
            'hip': EmulatedBoard(1, physics=self.physics['hip'], status_log=20000, **board_kwargs),
            'knee': EmulatedBoard(
                2, physics=self.physics['knee'], status_log=20000, **board_kwargs
            ),
        }
        configs = load_boards(CONFIG)
        self.configs = {
            name: dataclasses.replace(cfg, port=self.boards[name].address[1])
            for name, cfg in configs.items()
        }
        self.offset = 0.0  # added to the node clock: lets a test age commands instantly
        self.samples: dict[str, list[BoardSample]] = {'hip': [], 'knee': []}
        self.core = DriverCore(
            self.configs,
            ROBOT,
            DriverSettings(**{**RIG_SETTINGS, **(settings or {})}),
            calibrations,
            clock=lambda: time.monotonic() + self.offset,
            on_sample=lambda s: self.samples[s.name].append(s),
        )

    def start(self) -> 'Rig':
        for board in self.boards.values():
            board.start()
        self.core.open()
        self.core.activate()
        return self

    def stop(self) -> None:
        self.core.close()
        for board in self.boards.values():
            board.stop()

    def command(self, name: str, mode: int, setpoint: float) -> None:
        self.core.set_command(name, CommandRequest(mode, setpoint, received=self.core.clock()))

    def commands(self, name: str) -> list[proto.Command]:
        return [r.packet for r in self.boards[name].received(proto.Command)]  # type: ignore[misc]

    def quiesce(self) -> None:
        """Stop every board's stream and let the last packets arrive."""
        for board in self.boards.values():
            board.faults.silent = True
        time.sleep(0.15)


@pytest.fixture
def rig() -> Iterator[Rig]:
    r = Rig().start()
    yield r
    r.stop()


# -- streaming ------------------------------------------------------------------------------


def test_two_boards_stream_and_every_status_is_published(rig: Rig):
    time.sleep(1.5)
    rig.quiesce()
    for name, board in rig.boards.items():
        link = rig.core.links[name]
        assert board.counters.status_sent > 1000
        # every status that left the board was accepted; the few that arrived while the other
        # session was still opening (before activate) are accepted but not published, and one
        # more than MAX_BACKLOG behind a newer one (this host stalled) is dropped, counted
        assert link.seq.accepted == board.counters.status_sent
        assert link.published == len(rig.samples[name])
        behind = link.drops.pop('superseded (host behind)', 0)
        assert link.published + link.unpublished + behind == board.counters.status_sent
        assert behind <= 0.05 * board.counters.status_sent
        assert link.seq.lost == 0 and not link.drops
        sequences = [s.sequence for s in rig.samples[name]]
        assert len(sequences) + behind >= sequences[-1] - sequences[0] + 1
        assert sequences == sorted(set(sequences))  # in order, none twice
    assert not rig.core.unknown_senders


def test_samples_follow_hyposea_kinematics_4_31(rig: Rig):
    rig.physics['hip'].rotor_angle = 3.0  # [rad] true, encoder zero at 0
    time.sleep(0.1)
    sample = rig.samples['hip'][-1]
    assert sample.rotor_angle == pytest.approx(3.0, abs=2 * 3.1416 / 8192)
    assert sample.joint_angle == pytest.approx(
        (sample.rotor_angle / 17.0 - sample.spring_deflection) / 1.0
    )
    assert not sample.calibrated and sample.spring_torque != sample.spring_torque  # NaN


# -- fault injection ------------------------------------------------------------------------


@pytest.mark.parametrize(
    ('fault', 'check'),
    [
        # Exact counts of each injected fault; seq.lost may exceed them by packets the kernel
        # dropped on a loaded machine (the soak test pins zero loss separately).
        ('loss', lambda link, n: link.seq.lost >= n),
        ('duplicate', lambda link, n: link.drops['duplicate'] == n and link.seq.lost == 0),
        ('reorder', lambda link, n: link.seq.reordered >= n - 1 and link.seq.lost <= 1),
        ('bad_crc', lambda link, n: link.drops['crc'] == n <= link.seq.lost),
        ('wrong_version', lambda link, n: link.drops['version'] == n <= link.seq.lost),
        ('truncate', lambda link, n: link.drops['short'] + link.drops['length'] == n),
    ],
)
# Tracked in docs/RELIABILITY.md ("Tests allowed a rerun"): real 1 kHz UDP timing under the
# parallel suite's load; failed once in ~10 parallel runs, never alone.
@pytest.mark.flaky(reruns=2, reruns_delay=1)
def test_injected_faults_are_counted_dropped_or_recovered(fault, check):
    r = Rig().start()
    try:
        board = r.boards['hip']
        setattr(board.faults, fault, 0.05)
        time.sleep(1.2)
        r.quiesce()
        link = r.core.links['hip']
        injected = board.counters.injected[fault]
        assert injected > 10, f'only {injected} {fault} injected'
        assert check(link, injected), (injected, link.seq, dict(link.drops))
        published = [s.sequence for s in r.samples['hip']]
        assert published == sorted(set(published))  # never twice, never backwards
        # the other board is unaffected (a re-opened session after a stall of this loaded
        # machine is not a packet fault)
        knee = r.core.links['knee']
        assert knee.seq.lost == 0 and knee.seq.duplicates == 0 and knee.seq.reordered == 0
        assert not set(knee.drops) & {*DecodeError.REASONS, 'duplicate', 'late'}
    finally:
        r.stop()


def test_packets_from_unknown_senders_are_counted_and_dropped(rig: Rig):
    link = rig.core.links['hip']
    intruder = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    intruder.bind(('127.0.0.1', 0))
    forged = proto.Status(1, link.session_id, 10**6, 0, 0, 0, 0.0, 42.0, 0.0, 0.0, 0, 0, 0, 0)
    for _ in range(25):
        intruder.sendto(proto.encode(forged), rig.core.address)
        intruder.sendto(b'garbage', rig.core.address)
    intruder.close()
    assert wait_for(lambda: sum(rig.core.unknown_senders.values()) == 50)
    assert all(s.sequence < 10**6 for s in rig.samples['hip'])
    socket_report = rig.core.reports()[-1]
    assert socket_report.level == DiagnosticLevel.WARN and '50 datagrams' in socket_report.message


def test_a_silent_board_is_reported_and_recovered(rig: Rig):
    board, link = rig.boards['knee'], rig.core.links['knee']
    time.sleep(0.2)
    board.faults.silent = True
    assert wait_for(lambda: link.silent)
    report = next(r for r in rig.core.reports() if r.name == 'knee')
    assert report.level == DiagnosticLevel.ERROR and report.message.startswith('silent')
    generated = board.counters.status_generated
    time.sleep(0.3)
    missed = board.counters.status_generated - generated
    board.faults.silent = False
    assert wait_for(lambda: not link.silent)
    assert link.silences == 1 and link.sessions_opened == 1
    assert link.seq.lost >= missed > 100
    assert any('COMMS' in event for event in link.fault_history)


def test_a_board_silent_longer_than_its_session_is_reopened():
    r = Rig(settings={'resession_timeout': 0.3}).start()
    try:
        board, link = r.boards['hip'], r.core.links['hip']
        board.faults.silent = True
        time.sleep(0.8)  # > board session timeout (500 ms): the board closed the session too
        board.faults.silent = False
        assert wait_for(lambda: link.sessions_opened == 2 and not link.silent)
        count = len(r.samples['hip'])
        assert wait_for(lambda: len(r.samples['hip']) > count + 100)
    finally:
        r.stop()


def test_boards_that_do_not_answer_fail_open_with_their_names():
    silent_ports = {}
    for name in ('hip', 'knee'):  # ports nobody listens on (47011/47012 may be a simulator's)
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
            probe.bind(('127.0.0.1', 0))
            silent_ports[name] = probe.getsockname()[1]
    boards = {
        n: dataclasses.replace(c, port=silent_ports[n]) for n, c in load_boards(CONFIG).items()
    }
    core = DriverCore(
        boards,
        ROBOT,
        DriverSettings(host_address='127.0.0.1', host_port=0, configure_timeout=0.3),
    )
    with pytest.raises(SessionError, match=r"no session with board\(s\) \['hip', 'knee'\]"):
        core.open()


def test_a_board_refusing_the_session_config_fails_open():
    r = Rig(hardware=HardwareLimits(max_current=10.0))  # boards.yaml asks for 20 A
    for board in r.boards.values():
        board.start()
    r.core.settings = dataclasses.replace(r.core.settings, configure_timeout=0.5)
    try:
        with pytest.raises(SessionError, match='no session'):
            r.core.open()
        assert r.core.links['hip'].drops['session refused: BAD_CONFIG'] >= 1
    finally:
        r.stop()


# -- safety, asserted on the packets the board received --------------------------------------


def _armed_rig(**kwargs) -> Rig:
    r = Rig(**kwargs).start()
    ok, message = r.core.arm(True)
    assert ok, message
    return r


def _wait_commands(r: Rig, name: str, after: int, count: int = 20) -> list[proto.Command]:
    assert wait_for(lambda: sum(c.sequence > after for c in r.commands(name)) >= count)
    return [c for c in r.commands(name) if c.sequence > after]


@pytest.mark.parametrize('action', ['estop', 'disarm', 'watchdog'])
@pytest.mark.flaky(reruns=2, reruns_delay=1)  # as above (docs/RELIABILITY.md)
def test_estop_disarm_and_watchdog_make_every_later_command_safe(action):
    r = _armed_rig(settings={'command_timeout': 0.05})
    try:
        for _ in range(20):
            r.command('hip', proto.Mode.DUTY, 0.3)
            time.sleep(0.005)
        assert any(c.mode == proto.Mode.DUTY for c in r.commands('hip'))
        with r.core._lock:  # no status is processed between reading the sequence and acting
            before = r.core.links['hip'].command_sequence
            if action == 'estop':
                r.core.set_estop(True)
            elif action == 'disarm':
                r.core.arm(False)
            else:
                r.offset += 0.0501  # the last command is now older than command_timeout
        later = _wait_commands(r, 'hip', before)
        assert all(c.mode == proto.Mode.DISABLED and c.setpoint == 0.0 for c in later)
        if action != 'watchdog':  # sent at once, not only in answer to the next status
            assert later[0].sequence == before + 1 and later[0].status_sequence == 0
        expected = {'estop': 'ESTOP', 'disarm': 'DISARMED', 'watchdog': 'COMMAND_TIMEOUT'}
        history = r.core.links['hip'].fault_history
        if action != 'disarm':  # disarmed is a state, not a fault event
            assert wait_for(lambda: any(expected[action] in e for e in history))
        # and the board really applies zero duty
        assert wait_for(lambda: r.boards['hip'].status_log()[-1].applied_duty == 0.0)
    finally:
        r.stop()


def _first_status(r: Rig, name: str, predicate) -> proto.Status:
    def matching() -> list[proto.Status]:
        return [s for s in r.boards[name].status_log() if predicate(s)]

    assert wait_for(lambda: bool(matching()))
    return matching()[0]


def _answers_from(r: Rig, name: str, status_sequence: int) -> list[proto.Command]:
    assert wait_for(
        lambda: sum(c.status_sequence >= status_sequence for c in r.commands(name)) >= 10
    )
    return [c for c in r.commands(name) if c.status_sequence >= status_sequence]


def test_overvoltage_from_regeneration_is_answered_by_the_next_command():
    r = _armed_rig(settings={'command_timeout': 5.0})  # the default trip: 46 V
    try:
        r.command('hip', proto.Mode.DUTY, 0.2)
        assert wait_for(lambda: any(c.mode == proto.Mode.DUTY for c in r.commands('hip')))
        r.physics['hip'].bus_voltage = 46.6  # regeneration pumps the bus up (4.6.4)
        first = _first_status(r, 'hip', lambda s: s.bus_voltage > 46.0)
        answers = _answers_from(r, 'hip', first.sequence)
        assert answers[0].status_sequence == first.sequence  # the answer to that very status
        assert all(c.mode == proto.Mode.DISABLED for c in answers)
        before = [c for c in r.commands('hip') if 0 < c.status_sequence < first.sequence]
        assert before and before[-1].mode == proto.Mode.DUTY
        link = r.core.links['hip']
        assert 'OVERVOLTAGE' in link.last_fault and not link.safety.armed
        assert r.core.links['knee'].safety.armed  # the other board is not affected
        ok, message = r.core.arm(True)
        assert not ok and 'bus voltage' in message  # no re-arm while the bus is high
    finally:
        r.stop()


def test_measured_overcurrent_is_answered_by_the_next_command():
    r = _armed_rig(settings={'command_timeout': 5.0})
    try:
        r.command('knee', proto.Mode.DUTY, 0.2)
        assert wait_for(lambda: any(c.mode == proto.Mode.DUTY for c in r.commands('knee')))
        r.physics['knee'].current_override = 26.0  # > 1.25 x 20 A
        first = _first_status(r, 'knee', lambda s: s.motor_current > 25.0)
        answers = _answers_from(r, 'knee', first.sequence)
        assert answers[0].status_sequence == first.sequence
        assert all(c.mode == proto.Mode.DISABLED for c in answers)
    finally:
        r.stop()


def test_over_limit_duty_is_refused_and_reported():
    r = _armed_rig(settings={'command_timeout': 5.0})
    try:
        with r.core._lock:
            before = r.core.links['hip'].command_sequence
            r.command('hip', proto.Mode.DUTY, 0.99)  # boards_sim.yaml: max_duty 0.95
        later = _wait_commands(r, 'hip', before)
        assert all(c.mode == proto.Mode.DISABLED for c in later)
        assert wait_for(lambda: 'limit' in r.core.links['hip'].last_reason)
    finally:
        r.stop()


def test_joint_range_and_the_knee_wiring_guard():
    knee = DcMotorPhysics(rotor_angle=17.0 * 2.9)  # theta_j 2.9 > joint_max 2.8 of the knee
    r = _armed_rig(settings={'command_timeout': 5.0}, knee_physics=knee)
    try:
        with r.core._lock:
            before = r.core.links['knee'].command_sequence
            r.command('knee', proto.Mode.DUTY, 0.1)  # outwards
        assert all(c.mode == proto.Mode.DISABLED for c in _wait_commands(r, 'knee', before))
        with r.core._lock:
            before = r.core.links['knee'].command_sequence
            r.command('knee', proto.Mode.DUTY, -0.05)  # back inwards: allowed
        assert all(c.mode == proto.Mode.DUTY for c in _wait_commands(r, 'knee', before))
        r.command('knee', proto.Mode.DISABLED, 0.0)
        knee.rotor_angle = 17.0 * 3.6  # beyond the 3.5 rad wiring limit: latched disarm
        first = _first_status(r, 'knee', lambda s: s.rotor_count > 3.55 * 17 * 8192 / 6.2832)
        r.command('knee', proto.Mode.DUTY, -0.05)
        answers = _answers_from(r, 'knee', first.sequence + 1)
        assert all(c.mode == proto.Mode.DISABLED for c in answers)
        assert not r.core.links['knee'].safety.armed
        assert 'wiring guard' in r.core.links['knee'].safety.latched_reason
    finally:
        r.stop()


def test_calibration_through_the_driver_then_joint_angles_are_true():
    phys = {
        'hip': DcMotorPhysics(joint_stop=-2.5, stop_side=-1, rotor_zero=1.3, hypo_zero=-0.2),
        'knee': DcMotorPhysics(joint_stop=2.8, stop_side=1, rotor_zero=-4.0, hypo_zero=0.7),
    }
    r = Rig(hip_physics=phys['hip'], knee_physics=phys['knee'], settings={}).start()
    try:
        names = r.core.start_calibration([])
        results = r.core.wait_calibration(names, timeout=30.0)
        assert set(results) == {'hip', 'knee'}
        assert results['hip'].spring_zero == pytest.approx(-0.2, abs=1e-3)
        assert results['knee'].spring_zero == pytest.approx(0.7, abs=1e-3)

        # released: the spring unloads (in real time, so slower on a loaded machine)
        def unloaded(name: str) -> bool:
            truth = float(spring_torque(phys[name].spring_deflection, ROBOT.actuators[name]))
            return abs(r.samples[name][-1].spring_torque - truth) < 0.1

        assert wait_for(lambda: all(unloaded(n) for n in names), timeout=10.0)
        for name in names:
            sample = r.samples[name][-1]
            assert sample.calibrated
            assert sample.joint_angle == pytest.approx(phys[name].joint_angle, abs=3e-3)
            true_torque = float(spring_torque(phys[name].spring_deflection, ROBOT.actuators[name]))
            assert sample.spring_torque == pytest.approx(true_torque, abs=0.1)  # (4.4)
        ok, message = r.core.arm(True)
        assert ok, message
    finally:
        r.stop()


def test_calibration_is_refused_while_armed():
    r = _armed_rig()
    try:
        with pytest.raises(SessionError, match='disarm first'):
            r.core.start_calibration(['hip'])
    finally:
        r.stop()


def test_a_calibration_from_before_a_board_reboot_is_discarded():
    # Board clocks run from (emulated) power-up; a calibration stamped later than the board's
    # clock now was made before a reboot, whose incremental encoder zeros are gone (8.4.4).
    now = time.monotonic()
    cals = {
        'hip': Calibration(1, 0.0, 0.0, board_time=now + 1e6, created=0.0),
        'knee': Calibration(2, 0.1, 0.2, board_time=now - 1.0, created=0.0),
    }
    r = Rig(settings={'allow_uncalibrated': False}, calibrations=cals).start()
    try:
        assert wait_for(lambda: len(r.samples['hip']) > 10 and len(r.samples['knee']) > 10)
        assert not r.samples['hip'][-1].calibrated and r.samples['knee'][-1].calibrated
        assert any('rebooted' in e for e in r.core.links['hip'].fault_history)
        ok, message = r.core.arm(True)
        assert not ok and 'hip: refused: board is not calibrated' in message
        assert not r.core.links['knee'].safety.armed  # all or nothing
    finally:
        r.stop()


def test_the_drivers_scalar_spring_law_is_jimi_description_4_4():
    # The driver evaluates (4.4) in scalar math on its 2 kHz path; it must be the shared law.
    from jimi_description.hyposea import spring_torque as shared
    from jimi_hardware.board_config import Calibration as Cal

    r = Rig(calibrations={'hip': Cal(1, 0.0, 0.0, 0.0, 0.0)}).start()
    try:
        for theta in (-1.5, -0.3, 0.0, 0.2, 1.1):
            r.physics['hip'].hypo_zero = theta  # the encoder reads theta: deflection = theta
            assert wait_for(
                lambda t=theta: (
                    bool(r.samples['hip'])
                    and abs(r.samples['hip'][-1].spring_deflection - t) < 1e-3
                )
            )
            sample = r.samples['hip'][-1]
            expected = float(shared(sample.spring_deflection, ROBOT.actuators['hip']))
            assert sample.spring_torque == pytest.approx(expected, rel=1e-12, abs=1e-12)
            assert sample.joint_torque == pytest.approx(1.0 * expected)  # G_je = 1 (4.19)
    finally:
        r.stop()


def test_boards_without_address_are_discovered_and_foreign_announces_counted():
    r = Rig(settings={'discovery_address': '127.0.0.1'})
    r.core.links['hip'].config = dataclasses.replace(r.configs['hip'], address='')
    r.core.links['knee'].config = dataclasses.replace(r.configs['knee'], address='')
    try:
        r.start()
        for name, board in r.boards.items():
            link = r.core.links[name]
            assert link.announce is not None and link.announce.board_id == board.board_id
            assert link.address == board.address
            assert board.received(proto.Discover)  # found by discovery, not configuration
        # a board nobody configured announces itself: counted, no session
        stray = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        stray.bind(('127.0.0.1', 0))
        announce = proto.Announce(77, (1, 0, 0), 1, 8192, 8192, 1000, 1)
        stray.sendto(proto.encode(announce), r.core.address)
        stray.close()
        assert wait_for(lambda: r.core.unknown_senders['announce of unknown board 77'] == 1)
    finally:
        r.stop()


@pytest.mark.filterwarnings('ignore::pytest.PytestUnhandledThreadExceptionWarning')
def test_a_failing_sample_consumer_makes_the_boards_safe_and_is_reported():
    # the I/O thread re-raises (the warning filtered here) after making every board safe
    r = _armed_rig(settings={'command_timeout': 5.0})
    try:
        r.command('hip', proto.Mode.DUTY, 0.1)
        assert wait_for(lambda: any(c.mode == proto.Mode.DUTY for c in r.commands('hip')))

        def broken(sample: BoardSample) -> None:
            raise RuntimeError('publisher gone')

        r.core.on_sample = broken
        assert wait_for(lambda: bool(r.core.io_error))
        assert r.commands('hip')[-1].mode == proto.Mode.DISABLED
        socket_report = r.core.reports()[-1]
        assert (
            socket_report.level == DiagnosticLevel.ERROR
            and 'publisher gone' in socket_report.message
        )
    finally:
        r.stop()


def test_a_host_behind_its_boards_acts_on_the_newest_status_only(rig: Rig):
    # A stalled I/O thread (here: one slow consumer call) lets STATUS packets queue in the
    # socket. The driver then takes them all at once and skips each board's STATUS more than
    # 5 ms behind its newest: the samples after the stall are current, not a worked-through
    # backlog, and the skipped ones are counted (not as lost packets).
    assert wait_for(lambda: len(rig.samples['knee']) > 50)
    stalled: list[int] = []

    def slow_once(sample: BoardSample) -> None:
        if not stalled:
            stalled.append(len(rig.samples['knee']))
            time.sleep(0.1)  # 100 periods of the boards' 1 kHz
        rig.samples[sample.name].append(sample)

    rig.core.on_sample = slow_once
    assert wait_for(lambda: bool(stalled) and len(rig.samples['knee']) > stalled[0] + 60)
    link = rig.core.links['knee']
    assert link.drops['superseded (host behind)'] >= 40  # the skipped backlog, counted
    assert link.seq.lost == 0  # received, so not lost
    after = [s.sequence for s in rig.samples['knee'][stalled[0] :]]
    jumps = [b - a for a, b in itertools.pairwise(after)]
    assert sum(j - 1 for j in jumps) >= 40  # jumped over the backlog behind 5 ms
    assert min(jumps) >= 1  # never twice, never backwards
