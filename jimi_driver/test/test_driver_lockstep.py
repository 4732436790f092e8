"""DriverCore against paced emulated boards (lockstep: the test owns the board clock).

The boards run no thread: the test advances their clock `t` (also the node clock), polls their
sockets and emits one STATUS per step (EmulatedBoard.poll / emit_status), then waits for the
driver's answer. With command_push the controller's command (push_command) reaches the board
within the same step and names the STATUS it answers; with stamp_board_time the samples carry
the board time. Waits are bounded generously and no wall-clock duration is asserted.
"""

from collections.abc import Callable, Iterator
import dataclasses
import threading
import time

import pytest
from test_driver_core import RIG_SETTINGS

from jimi_description.params import load_robot
from jimi_driver.driver_core import BoardSample, DriverCore, DriverSettings
from jimi_hardware import protocol as proto
from jimi_hardware.board_config import default_path, load_boards
from jimi_hardware.board_emulator_core import BoardFleet, DcMotorPhysics, EmulatedBoard
from jimi_hardware.safety import CommandRequest

CONFIG = default_path('boards_sim.yaml')
ROBOT = load_robot('as_built')
DT = 1e-3  # [s] one status period of the paced boards
WAIT = 10.0  # [s] wall: generous bound on any single wait (a loaded 2-core machine)


class PacedRig:
    """Two paced emulated boards (hip id 1, knee id 2) and a driver core on loopback."""

    def __init__(self, settings: dict | None = None) -> None:
        self.t = 0.0  # [s] the board clock and the node clock
        self.boards = {
            name: EmulatedBoard(
                board_id, physics=DcMotorPhysics(), clock=self.clock, status_log=1000
            )
            for name, board_id in (('hip', 1), ('knee', 2))
        }
        configs = {
            name: dataclasses.replace(cfg, port=self.boards[name].address[1])
            for name, cfg in load_boards(CONFIG).items()
        }
        self.samples: dict[str, dict[int, BoardSample]] = {'hip': {}, 'knee': {}}
        self._arrived = threading.Condition()
        self.core = DriverCore(
            configs,
            ROBOT,
            DriverSettings(**{**RIG_SETTINGS, **(settings or {})}),
            clock=self.clock,
            on_sample=self._on_sample,
        )

    def clock(self) -> float:
        return self.t

    def _on_sample(self, sample: BoardSample) -> None:
        with self._arrived:
            self.samples[sample.name][sample.sequence] = sample
            self._arrived.notify_all()

    def open(self) -> 'PacedRig':
        """core.open() while a helper thread serves the boards' sockets (discovery, sessions)."""
        with BoardFleet(list(self.boards.values())).serving():
            self.core.open()
        assert all(board.session_open for board in self.boards.values())
        self.core.activate()
        return self

    def close(self) -> None:
        self.core.close()
        for board in self.boards.values():
            board.stop()

    def step(self) -> dict[str, int | None]:
        """Advance the clock one period; every board polls and emits its STATUS."""
        self.t += DT
        sequences = {}
        for name, board in self.boards.items():
            board.poll()
            sequences[name] = board.emit_status(DT)
        return sequences

    def wait_sample(self, name: str, sequence: int) -> BoardSample:
        with self._arrived:
            assert self._arrived.wait_for(lambda: sequence in self.samples[name], WAIT), (
                f'{name}: status {sequence} never published'
            )
            return self.samples[name][sequence]

    def wait_answered(self, name: str, sequence: int) -> int:
        """Serve board `name` until a COMMAND naming `sequence` arrived; the newest answered."""
        board = self.boards[name]
        end = time.monotonic() + WAIT
        board.poll()
        while board.answered < sequence and time.monotonic() < end:
            if board.wait_readable(min(0.1, end - time.monotonic())):
                board.poll()
        return board.answered

    def commands(self, name: str) -> list[tuple[float, proto.Command]]:
        """(board time at receipt, COMMAND) in the order the board received them."""
        return [(r.time, r.packet) for r in self.boards[name].received(proto.Command)]  # type: ignore[misc]


@pytest.fixture
def paced() -> Iterator[Callable[..., PacedRig]]:
    rigs: list[PacedRig] = []

    def make(**settings) -> PacedRig:
        rig = PacedRig(settings)
        rigs.append(rig)
        return rig.open()

    yield make
    for rig in rigs:
        rig.close()


def _duty(k: int) -> float:
    return 0.01 * (k % 5)


def test_pushed_commands_answer_their_status_and_apply_from_the_next_period(paced):
    rig = paced(command_push=True, stamp_board_time=True)
    ok, message = rig.core.arm(True)
    assert ok, message
    pushed: dict[str, dict[int, float]] = {'hip': {}, 'knee': {}}  # status sequence -> duty
    for k in range(1, 51):
        sequences = rig.step()
        for name in rig.boards:
            sequence = sequences[name]
            assert sequence is not None
            sample = rig.wait_sample(name, sequence)
            # stamp_board_time: the sample is stamped with the board clock, which is t (up to
            # the float rounding of the wire's microseconds: board_time_us * 1e-6)
            assert sample.stamp == sample.board_time
            assert sample.board_time == pytest.approx(rig.t, abs=1e-9)
            rig.core.push_command(
                name,
                CommandRequest(
                    proto.Mode.DUTY, _duty(k), received=rig.t, status_sequence=sequence
                ),
                rig.t,
            )
            pushed[name][sequence] = _duty(k)
        for name in rig.boards:
            assert rig.wait_answered(name, sequences[name]) == sequences[name]
    rig.step()  # the status after the last push closes the period that push drove

    for name, board in rig.boards.items():
        statuses = {s.sequence: s for s in board.status_log()}
        assert len(statuses) == 51
        # apply_first: the command pushed in answer to status k drives period k + 1
        for sequence, duty in pushed[name].items():
            following = statuses[sequence + 1]
            assert following.mode == proto.Mode.DUTY and not following.fault_flags
            assert following.applied_duty == pytest.approx(duty, abs=1e-6)  # f32 on the wire
        for sequence in pushed[name]:  # the driver's view of the same statuses
            if sequence + 1 in rig.samples[name]:
                published = rig.samples[name][sequence + 1]
                assert published.applied_duty == pytest.approx(pushed[name][sequence], abs=1e-6)
        # every COMMAND names a status that existed when it arrived and that a push answered
        # (0 before the first push); the names never go back and never pass the last push
        received = rig.commands(name)
        named = [c.status_sequence for _, c in received]
        assert named == sorted(named)
        # one COMMAND per status: the push naming it. Only status 1 (no push before it) is
        # also answered by the driver's own decision on receipt, naming 0.
        assert named == [0, *sorted(pushed[name])]
        setpoints = [c.setpoint for _, c in received]
        assert setpoints[1:] == pytest.approx(list(pushed[name].values()), abs=1e-6)
        assert max(named) == max(pushed[name])
        assert set(named) <= {0, *pushed[name]}
        for arrival, command in received:
            emitted = [s.sequence for s in statuses.values() if s.board_time_us * 1e-6 <= arrival]
            assert command.status_sequence <= max(emitted, default=0)
        assert board.answered == max(pushed[name])


def _push_and_answer(rig: PacedRig, name: str, duty: float) -> int:
    sequence = rig.step()[name]
    assert sequence is not None
    rig.wait_sample(name, sequence)
    request = CommandRequest(proto.Mode.DUTY, duty, received=rig.t, status_sequence=sequence)
    rig.core.push_command(name, request, rig.t)
    assert rig.wait_answered(name, sequence) == sequence
    return sequence


def _statuses_without_push(rig: PacedRig, name: str, n: int) -> list[int]:
    """n more statuses nobody pushes an answer to; their sequences."""
    sequences = []
    for _ in range(n):
        sequence = rig.step()[name]
        assert sequence is not None
        rig.wait_sample(name, sequence)  # the driver decided on it before publishing it
        sequences.append(sequence)
    rig.boards[name].poll()
    return sequences


def test_a_late_controller_leaves_the_driver_answering_each_status_itself(paced):
    rig = paced(command_push=True, stamp_board_time=True)
    assert rig.core.arm(True)[0]
    for _ in range(5):
        last = _push_and_answer(rig, 'knee', 0.02)
    before = len(rig.commands('knee'))
    late = _statuses_without_push(rig, 'knee', 3)
    received = [c for _, c in rig.commands('knee')][before:]
    # the first status still had its answer (the push to the one before it); from the second
    # on the driver sends its own decision on each, on the newest pushed command
    assert len(received) == 2
    assert [c.status_sequence for c in received] == [last, last]
    assert [c.setpoint for c in received] == pytest.approx([0.02, 0.02], abs=1e-6)
    assert late[0] == last + 1


def test_a_safe_decision_goes_out_at_once_even_when_the_push_answered(paced):
    rig = paced(command_push=True, stamp_board_time=True)
    assert rig.core.arm(True)[0]
    _push_and_answer(rig, 'hip', 0.03)
    ok, _ = rig.core.arm(False)  # disarmed: every decision is the safe output
    assert ok
    before = len(rig.commands('hip'))
    _statuses_without_push(rig, 'hip', 2)
    received = [c for _, c in rig.commands('hip')][before:]
    assert len(received) >= 2 and all(c.setpoint == 0.0 for c in received)


def test_emit_status_without_a_session_returns_none_and_the_physics_stays():
    physics = DcMotorPhysics(rotor_angle=0.5, rotor_velocity=3.0)
    t = [0.0]
    board = EmulatedBoard(7, physics=physics, clock=lambda: t[0], status_log=10)
    try:
        assert not board.session_open
        for _ in range(5):
            t[0] += DT
            board.poll()
            assert board.emit_status(DT) is None
        assert (physics.rotor_angle, physics.rotor_velocity) == (0.5, 3.0)
        assert board.counters.status_generated == 0 and board.status_log() == []
        assert board.answered == 0
    finally:
        board.stop()
