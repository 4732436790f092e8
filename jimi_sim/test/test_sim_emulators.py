"""Protocol-level swap: a driver-side client decodes the emulated boards' and Vicon streams.

The client speaks jimi_hardware.protocol (SESSION_START, keep-alive COMMANDs, STATUS) to the
physics-backed boards and decodes the Tracker frames with jimi_hardware.vicon_stream. With loss
off no STATUS sequence number and no Vicon frame number may be missing; with loss on, the
missing fraction is the configured probability.
"""

import dataclasses
import math
import select
import socket
import threading
import time

import numpy as np
import pytest

from jimi_description.hyposea import spring_torque
from jimi_description.params import load_robot
from jimi_driver.driver_core import BoardSample, DriverCore, DriverSettings
from jimi_hardware import protocol as proto
from jimi_hardware.board_config import default_path, load_boards
from jimi_hardware.board_emulator_core import BoardFleet, EmulatedBoard, FaultConfig
from jimi_hardware.vicon_stream import decode_frame
from jimi_sim.emulation import RobotBoardPhysics, SharedRobot, ViconStreamer
from jimi_sim.physics import SimConfig
from jimi_sim.physics.sensors import VICON_BODIES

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


def test_shared_robot_calibrations_give_the_driver_the_true_joints_and_spring_torques():
    """SharedRobot.calibrations through the real driver: paced boards (clock t), the knee's
    encoders mounted backwards (rotor_direction = hypo_direction = -1), a few lockstep steps;
    the driver's joint angles and spring torques are the simulator's within two counts."""
    robot = load_robot('design')
    shared = SharedRobot(robot, SimConfig(), 'standing')
    configs = load_boards(default_path('boards_sim.yaml'))
    configs['knee'] = dataclasses.replace(configs['knee'], rotor_direction=-1, hypo_direction=-1)
    calibrations = shared.calibrations(configs)
    assert set(calibrations) == {'hip', 'knee'}
    for name, cal in calibrations.items():
        assert cal.board_id == configs[name].board_id
        assert cal.spring_zero == 0.0 and cal.board_time == 0.0

    t = [0.0]  # [s] the boards' clock and the node clock

    def clock() -> float:
        return t[0]

    boards = {
        name: EmulatedBoard(
            cfg.board_id,
            ('127.0.0.1', 0),
            RobotBoardPhysics(
                shared, name, cfg.counts_per_rev, cfg.rotor_direction, cfg.hypo_direction
            ),
            counts_per_rev=cfg.counts_per_rev,
            clock=clock,
            status_log=100,
        )
        for name, cfg in configs.items()
    }
    configs = {n: dataclasses.replace(c, port=boards[n].address[1]) for n, c in configs.items()}
    samples: dict[str, dict[int, BoardSample]] = {'hip': {}, 'knee': {}}
    arrived = threading.Condition()

    def on_sample(sample: BoardSample) -> None:
        with arrived:
            samples[sample.name][sample.sequence] = sample
            arrived.notify_all()

    settings = DriverSettings(
        host_address='127.0.0.1', host_port=0, resession_timeout=5.0, stamp_board_time=True
    )
    core = DriverCore(configs, robot, settings, clock=clock, on_sample=on_sample)
    try:
        with BoardFleet(list(boards.values())).serving():  # discovery and sessions
            core.open()
        # as motor_board_driver does: the calibration file is read once the sessions are open
        assert sorted(core.install_calibrations(calibrations)) == ['hip', 'knee']
        core.activate()
        joint_tol = 2 * 2 * math.pi / 8192  # [rad] two encoder counts of the joint
        checked = {'hip': 0, 'knee': 0}
        for _ in range(40):
            t[0] += 1e-3
            sequences = {}
            for name, board in boards.items():
                board.poll()
                sequences[name] = board.emit_status(1e-3)
            for name, sequence in sequences.items():
                assert sequence is not None
                truth = shared.sim.actuator_truth(name)  # the state both boards just sampled
                with arrived:
                    assert arrived.wait_for(lambda n=name, s=sequence: s in samples[n], 10.0)
                    sample = samples[name][sequence]
                assert sample.calibrated
                assert sample.joint_angle == pytest.approx(truth.joint_angle, abs=joint_tol)
                act = robot.actuators[configs[name].actuator]
                two_counts = (-joint_tol, joint_tol)  # of the hypocycloid encoder (G_je = 1)
                torque_tol = max(  # the torque of two counts of deflection (~0.12 N m)
                    abs(
                        float(spring_torque(truth.spring_deflection + d, act))
                        - truth.spring_torque
                    )
                    for d in two_counts
                )
                assert sample.spring_torque == pytest.approx(truth.spring_torque, abs=torque_tol)
                assert sample.spring_deflection == pytest.approx(
                    truth.spring_deflection, abs=joint_tol
                )
                if abs(truth.spring_deflection) > joint_tol:
                    checked[name] += 1
        # the robot sagged: the springs were loaded, not only at the trivial zero deflection
        assert checked['hip'] > 10 and checked['knee'] > 10
        # the knee's encoders really counted backwards: the raw counts oppose the truth
        knee = shared.sim.actuator_truth('knee')
        status = boards['knee'].status_log()[-1]
        assert status.rotor_count * (knee.rotor_angle - shared.zero['knee']) < 0
        assert status.hypo_count * knee.spring_deflection < 0
    finally:
        core.close()
        for board in boards.values():
            board.stop()


def test_a_paused_shared_robot_is_frozen_and_resumes_where_it_was():
    # The free-running emulator starts paused until the controller is armed: the boards keep
    # answering, the simulated robot does not move (it would collapse before arming).
    shared = SharedRobot(load_robot('design'), SimConfig(), 'standing')
    shared.paused = True
    q0 = shared.sim.q.copy()
    for _ in range(200):
        shared.advance('hip', 1e-3, 0.3)
        shared.advance('knee', 1e-3, -0.3)
    assert shared.sim.t == 0.0 and (shared.sim.q == q0).all()
    assert shared.duty == {'hip': 0.3, 'knee': -0.3}  # commands still taken
    shared.paused = False
    for _ in range(50):
        shared.advance('hip', 1e-3, 0.0)
    assert shared.sim.t == pytest.approx(0.05, abs=1e-9)  # from 0, not the paused time


def test_a_paused_robot_is_still_seen_by_the_vicon_and_the_stream_goes_on_after():
    # The cameras do not stop with the simulation's time: the frozen robot streams frames of
    # its one pose (the estimator settles before arming), numbered on; none while running.
    shared = SharedRobot(load_robot('design'), SimConfig(), 'standing')
    shared.take_vicon()
    shared.paused = True
    frames = [shared.frozen_vicon() for _ in range(5)]
    bodies = sorted(VICON_BODIES)
    assert all(sorted(r.body for r in f) == bodies for f in frames)
    numbers = [f[0].frame_number for f in frames]
    assert numbers == list(range(numbers[0], numbers[0] + 5))
    truth = {r.body: r.position for r in frames[0]}
    for f in frames[1:]:  # the same pose, up to the Vicon's noise
        for r in f:
            assert np.linalg.norm(r.position - truth[r.body]) < 0.01  # [m]
    assert shared.sim.t == 0.0
    shared.paused = False
    assert shared.frozen_vicon() == []
    for _ in range(40):
        shared.advance('hip', 1e-3, 0.0)
    later = shared.take_vicon()
    assert later and min(r.frame_number for r in later) > numbers[-1]
