"""Protocol-level swap: a driver-side client decodes the emulated boards' and Vicon streams.

The client speaks jimi_driver.protocol (SESSION_START, keep-alive COMMANDs, STATUS) to the
physics-backed boards and decodes the Tracker frames with jimi_driver.vicon_stream. With loss
off no STATUS sequence number and no Vicon frame number may be missing; with loss on, the
missing fraction is the configured probability.
"""

import select
import socket
import time

import pytest

from jimi_description.params import load_robot
from jimi_driver import protocol as proto
from jimi_driver.board_emulator_core import BoardFleet, EmulatedBoard, FaultConfig
from jimi_driver.vicon_stream import decode_frame
from jimi_sim.emulation import RobotBoardPhysics, SharedRobot, ViconStreamer
from jimi_sim.physics import SimConfig

LOSS = 0.1


def _stream(duration: float) -> dict:
    shared = SharedRobot(load_robot('design'), SimConfig(), 'standing')
    boards = [
        EmulatedBoard(1, ('127.0.0.1', 0), RobotBoardPhysics(shared, 'hip'), FaultConfig()),
        EmulatedBoard(
            2, ('127.0.0.1', 0), RobotBoardPhysics(shared, 'knee'), FaultConfig(loss=LOSS, seed=5)
        ),
    ]
    host = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    host.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
    host.bind(('127.0.0.1', 0))
    host.setblocking(False)
    vicon_rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    vicon_rx.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
    vicon_rx.bind(('127.0.0.1', 0))
    vicon_rx.setblocking(False)
    streamer = ViconStreamer(vicon_rx.getsockname())
    sequences: dict[int, list[int]] = {1: [], 2: []}
    frames: list[int] = []
    with BoardFleet(boards):
        for b in boards:
            start = proto.SessionStart(b.board_id, 77, 1000, 50, 20.0, 0.95, 42.0, 48.0, 500)
            host.sendto(proto.encode(start), b.address)
        t_end = time.monotonic() + duration
        next_keepalive = 0.0
        command_seq = 0
        while time.monotonic() < t_end:
            now = time.monotonic()
            if now >= next_keepalive:  # the driver's commands keep the sessions open
                command_seq += 1
                for b in boards:
                    cmd = proto.Command(b.board_id, 77, command_seq, proto.Mode.DISABLED,
                                        0.0, 20.0, 0.95, 42.0)  # fmt: skip
                    host.sendto(proto.encode(cmd), b.address)
                next_keepalive = now + 0.02
            streamer.send(shared.take_vicon())
            readable, _, _ = select.select([host, vicon_rx], [], [], 0.005)
            if host in readable:
                while True:
                    try:
                        data, _ = host.recvfrom(proto.MAX_PACKET_SIZE)
                    except BlockingIOError:
                        break
                    packet = proto.decode(data)
                    if isinstance(packet, proto.Status):
                        sequences[packet.board_id].append(packet.sequence)
            if vicon_rx in readable:
                while True:
                    try:
                        data, _ = vicon_rx.recvfrom(4096)
                    except BlockingIOError:
                        break
                    frames.append(decode_frame(data).frame_number)
    host.close()
    vicon_rx.close()
    streamer.close()
    return {'sequences': sequences, 'frames': frames, 'sim_time': shared.sim.t}


def _missing(numbers: list[int]) -> tuple[int, int]:
    """(missing, expected) between the first and last number seen."""
    expected = numbers[-1] - numbers[0] + 1
    return expected - len(set(numbers)), expected


def _check(result: dict, duration: float, loss_tolerance: float) -> None:
    hip, knee = result['sequences'][1], result['sequences'][2]
    # It really streamed. A loaded 2-core machine starves the boards' threads (they skip
    # deadlines instead of bursting, which is not loss): only a floor of 10 % is asserted.
    assert len(hip) > 0.1 * 1000 * duration
    assert _missing(hip)[0] == 0  # loss off: nothing lost
    missing, expected = _missing(knee)
    assert missing / expected == pytest.approx(LOSS, abs=loss_tolerance)
    frames = result['frames']
    assert len(frames) > 0.5 * 500 * result['sim_time']  # Vicon follows the sim clock
    assert _missing(frames)[0] == 0
    assert result['sim_time'] > 0.1 * duration  # the physics followed the boards' clock


def test_emulated_streams_short():
    _check(_stream(3.0), 3.0, 0.04)


@pytest.mark.slow
def test_emulated_streams_60_s():
    _check(_stream(60.0), 60.0, 0.01)
