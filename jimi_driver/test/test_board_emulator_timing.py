"""When an emulated board applies a command: on receipt, as a motor board does.

A free-running board steps its physics once per status period. The period that closes when a
command arrived part-way through it ran the previous duty until the command and the new duty
after it, so the physics sees their time-weighted mean; the next period runs the new duty
whole. A paced (lockstep) board, whose clock stops while the host answers, runs the whole
period on the command that answered the last STATUS.
"""

from dataclasses import dataclass, field
import socket

import pytest

from jimi_hardware import protocol as proto
from jimi_hardware.board_emulator_core import DcMotorPhysics, EmulatedBoard, MotorSample
from jimi_hardware.codec import JIMI_V1

PERIOD = 1e-3  # [s] status period


@dataclass
class RecordingPhysics:
    """A DC motor that remembers the duty of every step."""

    motor: DcMotorPhysics = field(default_factory=DcMotorPhysics)
    duties: list[float] = field(default_factory=list)

    def step(self, dt: float, duty: float) -> MotorSample:
        self.duties.append(duty)
        return self.motor.step(dt, duty)


class Host:
    """The host side on loopback: opens a session and sends duty commands."""

    def __init__(self, board: EmulatedBoard, clock: list[float]) -> None:
        self.board, self.clock = board, clock
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(('127.0.0.1', 0))
        self.sequence = 0

    def send(self, packet: proto.Packet) -> None:
        self.sock.sendto(JIMI_V1.encode(packet), self.board.address)
        self.board.poll()  # handled at the board clock's current time

    def open(self) -> None:
        self.send(proto.SessionStart(self.board.board_id, 9, 1000, 50, 10.0, 1.0, 30.0, 45.0, 500))
        assert self.board.session_open

    def duty(self, value: float) -> None:
        self.sequence += 1
        self.send(
            proto.Command(
                self.board.board_id, 9, self.sequence, proto.Mode.DUTY, value, 10.0, 1.0, 30.0
            )
        )

    def close(self) -> None:
        self.sock.close()


@pytest.fixture
def rig():
    clock = [0.0]
    physics = RecordingPhysics()
    board = EmulatedBoard(3, bind=('127.0.0.1', 0), physics=physics, clock=lambda: clock[0])
    host = Host(board, clock)
    host.open()
    tick(board, clock)  # the first sample: the board knows its bus voltage from here on
    yield board, host, physics, clock
    host.close()
    board.stop()


def tick(board: EmulatedBoard, clock: list[float]) -> None:
    """The free-running board's status tick at the clock's time, one period after the last."""
    board._send_status(board._session, clock[0], PERIOD)  # the thread's call, without the thread


def test_command_arriving_mid_period_drives_the_rest_of_that_period(rig):
    board, host, physics, clock = rig
    clock[0] = 0.010
    tick(board, clock)  # no command yet: zero duty
    clock[0] = 0.0103  # the host answers 0.3 ms after the STATUS
    host.duty(0.5)
    clock[0] = 0.011
    tick(board, clock)
    clock[0] = 0.012
    tick(board, clock)
    assert physics.duties[-2] == pytest.approx(0.7 * 0.5)  # 0.3 ms of 0, 0.7 ms of 0.5
    assert physics.duties[-1] == pytest.approx(0.5)  # the whole next period
    assert board.applied_duty == pytest.approx(0.5)  # the duty in force, as the STATUS says


def test_a_later_command_replaces_the_duty_from_its_arrival(rig):
    board, host, physics, clock = rig
    host.duty(0.4)
    clock[0] = 0.001
    tick(board, clock)
    clock[0] = 0.0019  # answered late: 0.9 ms into the period
    host.duty(-0.2)
    clock[0] = 0.002
    tick(board, clock)
    assert physics.duties[-1] == pytest.approx(0.9 * 0.4 + 0.1 * -0.2)


def test_paced_board_runs_the_whole_period_on_the_answering_command(rig):
    board, host, physics, clock = rig
    clock[0] = 0.0003
    host.duty(0.5)
    clock[0] = 0.001
    board.emit_status(PERIOD)  # lockstep's call: the clock stood still while the host answered
    assert physics.duties[-1] == pytest.approx(0.5)


def test_watchdog_still_zeroes_a_stale_command(rig):
    board, host, physics, clock = rig
    host.duty(0.5)
    clock[0] = 0.2  # 200 ms without a command > command_timeout_ms 50
    tick(board, clock)
    assert physics.duties[-1] == 0.0
    assert board.fault_flags & proto.Fault.COMMAND_TIMEOUT
