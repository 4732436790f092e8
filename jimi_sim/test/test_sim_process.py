"""End to end: the installed `simulator` executable as a process, seen from another process."""

import itertools
from pathlib import Path
import signal
import subprocess
import time

import numpy as np
import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, QoSReliabilityPolicy, qos_profile_sensor_data

pytest.importorskip('jimi_msgs.msg')
from rosgraph_msgs.msg import Clock

from jimi_description.params import load_robot
from jimi_msgs.msg import RobotState, SimEnergy

EXE = (
    Path(__file__).resolve().parents[2] / 'install' / 'jimi_sim' / 'lib' / 'jimi_sim' / 'simulator'
)
RELIABLE = QoSProfile(depth=50, reliability=QoSReliabilityPolicy.RELIABLE)


def _free_udp_port() -> int:
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(('127.0.0.1', 0))
        return int(s.getsockname()[1])


@pytest.mark.e2e
@pytest.mark.skipif(not EXE.exists(), reason='workspace not built (make setup)')
def test_simulator_process_publishes_clock_truth_and_energy_and_stops_on_sigint(ros_env):
    args = [
        '-p',
        'real_time_factor:=5.0',
        '-p',
        'ground_truth_state:=true',
        '-p',
        'initial_state:=drop',
    ]
    proc = subprocess.Popen(
        [str(EXE), '--ros-args', *args], env=ros_env, stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT, text=True,
    )  # fmt: skip
    context = Context()
    rclpy.init(context=context)
    node = rclpy.create_node('sim_e2e_client', context=context)
    clocks, states, energies = [], [], []
    node.create_subscription(Clock, '/clock', clocks.append, RELIABLE)
    node.create_subscription(RobotState, 'robot_state', states.append, qos_profile_sensor_data)
    node.create_subscription(SimEnergy, 'simulator/ground_truth/energy', energies.append, RELIABLE)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        end = time.monotonic() + 60.0
        while time.monotonic() < end and not (len(clocks) > 50 and states and energies):
            executor.spin_once(timeout_sec=0.1)
            assert proc.poll() is None, proc.stdout.read() if proc.stdout else ''
        assert len(clocks) > 50 and states and energies
        assert states[-1].status_flags & RobotState.STATUS_GROUND_TRUTH
        e = energies[-1]  # (a passive robot may fall: only the foot collides, so no sign check)
        parts = e.kinetic + e.potential + e.spring + e.inductor + e.rotor_kinetic
        assert e.total == pytest.approx(parts, abs=1e-9)
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            rc = proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            rc = proc.wait()
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    assert rc == 0, proc.stdout.read() if proc.stdout else ''


BOARD_EMULATOR = EXE.parent / 'board_emulator'
DRIVER = EXE.parents[3] / 'jimi_driver' / 'lib' / 'jimi_driver' / 'motor_board_driver'
BOARDS_SIM = Path(__file__).resolve().parents[2] / 'jimi_hardware' / 'config' / 'boards_sim.yaml'


@pytest.mark.e2e
@pytest.mark.skipif(not DRIVER.exists(), reason='jimi_driver not built')
def test_the_real_driver_reads_the_emulated_boards(ros_env, tmp_path):
    """Protocol-level swap: motor_board_driver, unchanged, streams the simulated HypoSEAs."""
    import yaml

    boards = yaml.safe_load(BOARDS_SIM.read_text())  # on free ports: tests run in parallel
    for entry in boards['boards'].values():
        entry['port'] = _free_udp_port()
    boards_file = tmp_path / 'boards.yaml'
    boards_file.write_text(yaml.safe_dump(boards))
    emulator = subprocess.Popen(
        [str(BOARD_EMULATOR), '--ros-args', '-p', 'vicon:=false',
         '-p', f'boards_file:={boards_file}'], env=ros_env,
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )  # fmt: skip
    time.sleep(2.0)
    driver = subprocess.Popen(
        [str(DRIVER), '--ros-args', '-p', f'boards_file:={boards_file}',
         '-p', f'host_port:={_free_udp_port()}',
         '-p', f'calibration_file:={tmp_path / "calibration.yaml"}'], env=ros_env,
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )  # fmt: skip
    from jimi_msgs.msg import ActuatorState

    context = Context()
    rclpy.init(context=context)
    node = rclpy.create_node('sim_swap_client', context=context)
    states: dict[str, list] = {'hip': [], 'knee': []}
    for name, box in states.items():
        node.create_subscription(
            ActuatorState, f'actuators/{name}/state', box.append, qos_profile_sensor_data
        )
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        end = time.monotonic() + 60.0
        while time.monotonic() < end and min(len(b) for b in states.values()) < 200:
            executor.spin_once(timeout_sec=0.1)
            assert emulator.poll() is None, emulator.stdout.read() if emulator.stdout else ''
        assert min(len(b) for b in states.values()) >= 200
        knee = states['knee'][-1]
        assert knee.board_id == 2 and knee.bus_voltage == pytest.approx(42.0, abs=0.5)
        sequences = [s.sequence for s in states['knee']]
        # increasing within a session (a loaded machine may make the driver reopen one,
        # which restarts the board's sequence at 1)
        steps = [b - a for a, b in itertools.pairwise(sequences)]
        assert sum(d > 0 for d in steps) >= 0.9 * len(steps)
    finally:
        for proc in (driver, emulator):
            proc.send_signal(signal.SIGINT)
        for proc in (driver, emulator):
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    assert emulator.returncode == 0, emulator.stdout.read() if emulator.stdout else ''


VICON_EMULATOR = EXE.parent / 'vicon_emulator'
BRIDGE = DRIVER.parent / 'vicon_bridge'


@pytest.mark.e2e
@pytest.mark.skipif(not BRIDGE.exists(), reason='jimi_driver not built')
def test_the_real_vicon_bridge_reads_the_emulated_stream_back_into_the_plane(ros_env):
    """Tilted-backboard Vicon frames (7.2) from vicon_emulator come out of vicon_bridge in the
    robot's x-z plane: y = 0 and a pure pitch, at the simulated 500 Hz."""
    port = _free_udp_port()
    bridge = subprocess.Popen(
        [str(BRIDGE), '--ros-args', '-p', f'port:={port}', '-p', 'address:=127.0.0.1'],
        env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )  # fmt: skip
    emulator = subprocess.Popen(
        [str(VICON_EMULATOR), '--ros-args', '-p', f'vicon_port:={port}',
         '-p', 'initial_state:=standing', '-p', 'vicon_position_noise_std:=0.0',
         '-p', 'vicon_angle_noise_std:=0.0'],
        env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )  # fmt: skip
    from geometry_msgs.msg import PoseStamped

    context = Context()
    rclpy.init(context=context)
    node = rclpy.create_node('sim_vicon_client', context=context)
    poses: list = []
    node.create_subscription(PoseStamped, 'vicon/body/pose', poses.append, qos_profile_sensor_data)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        end = time.monotonic() + 60.0
        while time.monotonic() < end and len(poses) < 100:
            executor.spin_once(timeout_sec=0.1)
            assert emulator.poll() is None, emulator.stdout.read() if emulator.stdout else ''
        assert len(poses) >= 100
        p = poses[-1].pose
        assert abs(p.position.y) < 1e-6  # back in the robot's plane
        assert abs(p.orientation.x) < 1e-6 and abs(p.orientation.z) < 1e-6  # pitch only
        # The passive robot (motors shorted) sags and, on a slow machine, has fallen before the
        # subscriber is matched. Only the foot collides (3.2), so a fallen robot folds about its
        # foot: the tracked body stays within the robot's length of the ground, never further.
        robot = load_robot('design')
        reach = robot.body.length + robot.thigh.length + robot.shank.length  # [m]
        assert -reach - 0.05 < p.position.z < reach + 0.05
    finally:
        for proc in (emulator, bridge):
            proc.send_signal(signal.SIGINT)
        for proc in (emulator, bridge):
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    assert emulator.returncode == 0, emulator.stdout.read() if emulator.stdout else ''


def _spin_until(executor, done, procs, timeout=60.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end and not done():
        executor.spin_once(timeout_sec=0.1)
        for proc in procs:
            assert proc.poll() is None, proc.stdout.read() if proc.stdout else ''
    return done()


def _stop(procs):
    for proc in procs:
        proc.send_signal(signal.SIGINT)
    for proc in procs:
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


@pytest.mark.e2e
@pytest.mark.skipif(not BRIDGE.exists(), reason='jimi_driver not built')
def test_the_bridge_calibrates_its_frame_from_the_backboard_markers_and_keeps_it(
    ros_env, tmp_path
):
    """A Vicon frame placed anywhere (yaw, origin) is found from the four backboard markers by
    ~/calibrate_frame: before it the poses leave the robot's plane, after it they are back in
    it, and a bridge started later reads the written calibration file."""
    from geometry_msgs.msg import PoseStamped
    from std_srvs.srv import Trigger

    from jimi_hardware.vicon_calibration import load_calibration

    port, file = _free_udp_port(), tmp_path / 'vicon_calibration.yaml'
    bridge_cmd = [str(BRIDGE), '--ros-args', '-p', f'port:={port}', '-p', 'address:=127.0.0.1',
                  '-p', f'calibration_file:={file}']  # fmt: skip
    emulator = subprocess.Popen(
        [str(VICON_EMULATOR), '--ros-args', '-p', f'vicon_port:={port}',
         '-p', 'initial_state:=standing', '-p', 'vicon_yaw:=0.6',
         '-p', 'vicon_origin:=[1.5, -0.7, 0.2]', '-p', 'backboard_markers:=true',
         '-p', 'vicon_position_noise_std:=0.0005', '-p', 'vicon_angle_noise_std:=0.0'],
        env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )  # fmt: skip
    bridge = subprocess.Popen(
        bridge_cmd, env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )
    context = Context()
    rclpy.init(context=context)
    node = rclpy.create_node('vicon_calibration_client', context=context)
    poses: list = []
    node.create_subscription(PoseStamped, 'vicon/body/pose', poses.append, qos_profile_sensor_data)
    client = node.create_client(Trigger, 'vicon_bridge/calibrate_frame')
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    procs = [emulator, bridge]
    try:
        assert _spin_until(executor, lambda: len(poses) >= 100, procs)
        assert abs(poses[-1].pose.position.y) > 0.1  # the default frame is wrong here
        assert client.wait_for_service(timeout_sec=20.0)
        future = client.call_async(Trigger.Request())
        assert _spin_until(executor, future.done, procs, timeout=20.0)
        response = future.result()
        assert response.success, response.message
        assert 'written to' in response.message
        stored = load_calibration(file)
        assert stored is not None and stored.transform is not None
        assert stored.transform.yaw == pytest.approx(0.6, abs=2e-3)
        assert np.allclose(stored.transform.origin, (1.5, -0.7, 0.2), atol=3e-3)
        poses.clear()
        assert _spin_until(executor, lambda: len(poses) >= 50, procs)
        assert all(abs(p.pose.position.y) < 5e-3 for p in poses[-20:])  # back in the plane
        _stop([bridge])
        procs = [emulator, subprocess.Popen(
            bridge_cmd, env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
            text=True,
        )]  # fmt: skip
        poses.clear()
        assert _spin_until(executor, lambda: len(poses) >= 50, procs)
        assert all(abs(p.pose.position.y) < 5e-3 for p in poses[-20:])  # read from the file
    finally:
        _stop(procs)
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
