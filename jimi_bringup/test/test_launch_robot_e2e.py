"""`jimi launch robot` with the real nodes: every topic of the contract appears with its type,
the sensor streams run at their configured rates (in the time of their own stamps, so a slow
machine does not fail it), and Ctrl-C stops the whole graph.
"""

from collections.abc import Iterator
import itertools
import os
from pathlib import Path
import re
import signal
import statistics
import threading
import time

import numpy as np
import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
import yaml

from jimi_bringup.launching.description import load_description
from jimi_bringup.launching.packages import find_launch_file
from jimi_bringup.launching.resolve import resolve

pytestmark = [pytest.mark.e2e, pytest.mark.slow]
TIMEOUT = 90.0  # s

# CONTRIBUTING.md's topic graph, as source:=sim publishes it (no driver: the simulator does).
SIM_TOPICS = {
    '/actuators/hip/state': 'jimi_msgs/msg/ActuatorState',
    '/actuators/knee/state': 'jimi_msgs/msg/ActuatorState',
    '/actuators/hip/command': 'jimi_msgs/msg/ActuatorCommand',
    '/actuators/knee/command': 'jimi_msgs/msg/ActuatorCommand',
    '/actuators/hip/estimate': 'jimi_msgs/msg/HypoSeaEstimate',
    '/actuators/knee/estimate': 'jimi_msgs/msg/HypoSeaEstimate',
    '/joint_states': 'sensor_msgs/msg/JointState',
    '/vicon/body/pose': 'geometry_msgs/msg/PoseStamped',
    '/vicon/thigh/pose': 'geometry_msgs/msg/PoseStamped',
    '/vicon/shank/pose': 'geometry_msgs/msg/PoseStamped',
    '/robot_state': 'jimi_msgs/msg/RobotState',
    '/joint_torque_command': 'jimi_msgs/msg/JointTorqueCommand',
    '/controller/status': 'jimi_msgs/msg/ControllerStatus',
    '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
    '/clock': 'rosgraph_msgs/msg/Clock',
}


# Published in-process by the composed graph (jimi_robot) under source:=sim: the recorder
# takes them from its telemetry batches.
COMPOSED_TOPICS = {
    '/actuators/hip/command', '/actuators/knee/command', '/actuators/hip/estimate',
    '/actuators/knee/estimate', '/robot_state', '/joint_torque_command', '/controller/status',
}  # fmt: skip


# source:=sim_udp: the driver and the bridge publish the same topics (wall-clock time, no
# /clock); the board emulator publishes its ground truth.
UDP_TOPICS = {t: ty for t, ty in SIM_TOPICS.items() if t != '/clock'} | {
    '/board_emulator/ground_truth/robot_state': 'jimi_msgs/msg/RobotState',
}


def private_ports(tmp_path: Path) -> list[str]:
    """Launch arguments giving this test's sim_udp graph UDP ports of its own (the DDS domain
    isolates topics, not sockets: another sim_udp run on the machine must not cross-talk)."""
    from jimi_bringup.demo_graph import private_udp_ports

    boards_file, ports = private_udp_ports(tmp_path)
    overrides = tmp_path / 'ports.yaml'
    overrides.write_text(yaml.safe_dump(ports))
    return [f'boards_file:={boards_file}', f'overrides:={overrides}']


def check_bag(bag: Path, output: str, without: tuple[str, ...] = ()) -> None:
    """The bag of record:=true holds every contract topic (but `without`) and as many messages
    as the recorder says it wrote, read back by both rosbags and mcap."""
    from mcap.reader import make_reader
    from rosbags.rosbag2 import Reader

    written = re.findall(r'\[recorder\]\s+total: (\d+) written', output)
    assert written, output
    with Reader(bag) as reader:
        by_rosbags = sum(1 for _ in reader.messages())
        topics = {c.topic: c.msgtype for c in reader.connections}
    (mcap_file,) = bag.glob('*.mcap')
    with mcap_file.open('rb') as f:
        by_mcap = sum(1 for _ in make_reader(f).iter_messages())
    assert by_rosbags == by_mcap == int(written[-1])
    missing = {t for t, ty in SIM_TOPICS.items() if topics.get(t) != ty and t not in without}
    assert not missing, f'not in the bag: {missing}'


def skip_unless_installed(source: str) -> None:
    path = find_launch_file('robot')
    assert path is not None
    plan = resolve(load_description(path), {'source': source})
    if plan.problems:
        pytest.skip('robot nodes not installed yet: ' + '; '.join(plan.problems))


class Graph:
    """A private-context node that reads the graph and samples joint_states stamps."""

    def __init__(self) -> None:
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('robot_e2e_probe', context=self.context)
        self.stamps: list[float] = []  # s, header stamps of joint_states
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT)
        self.node.create_subscription(JointState, '/joint_states', self._on_joints, qos)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.thread.start()

    def _on_joints(self, msg: JointState) -> None:
        self.stamps.append(msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9)

    def recorded(self, topic: str) -> bool:
        """The recorder reads the topic, or the container's telemetry that carries it."""
        readers = {i.node_name for i in self.node.get_subscriptions_info_by_topic(topic)}
        if 'jimi_bag_recorder' in readers:
            return True
        if topic in COMPOSED_TOPICS:
            telemetry = self.node.get_subscriptions_info_by_topic('/jimi_robot/telemetry')
            return any(i.node_name == 'jimi_bag_recorder' for i in telemetry)
        return False

    def topics(self) -> dict[str, list[str]]:
        return dict(self.node.get_topic_names_and_types())

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def _await_messages(node, topic: str, deadline: float) -> bool:
    """Wait (until `deadline`, monotonic [s]) for a message on `topic` in the node's context."""
    from jimi_msgs.msg import RobotState  # type: ignore[attr-defined]

    got: list[object] = []
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
    sub = node.create_subscription(RobotState, topic, got.append, qos)
    try:
        while not got and time.monotonic() < deadline:
            time.sleep(0.1)  # the Graph's executor thread spins the node
        return bool(got)
    finally:
        node.destroy_subscription(sub)


@pytest.fixture
def graph(ros_env: dict[str, str]) -> Iterator[Graph]:
    g = Graph()
    yield g
    g.close()


@pytest.mark.parametrize('source', ['sim', 'sim_udp'])
def test_robot_brings_up_the_whole_topic_graph(
    ros_env: dict[str, str], graph: Graph, source: str, tmp_path: Path
) -> None:
    from test_launch_e2e import Launch

    skip_unless_installed(source)
    expected = SIM_TOPICS if source == 'sim' else UDP_TOPICS
    first = 'simulator' if source == 'sim' else 'board_emulator'
    bag = tmp_path / 'bag'
    extra = ['record:=true', f'bag:={bag}'] if source == 'sim' else private_ports(tmp_path)
    launch = Launch(ros_env, 'robot', f'source:={source}', *extra)
    try:
        pids = [launch.pid_of(n) for n in (first, 'jimi_robot')]  # the composed graph
        deadline = time.monotonic() + TIMEOUT
        missing: dict[str, str] = dict(expected)
        while missing and time.monotonic() < deadline:
            topics = graph.topics()
            missing = {t: ty for t, ty in expected.items() if ty not in topics.get(t, [])}
            time.sleep(0.5)
        assert not missing, f'topics never appeared: {missing}\n{launch.text()}'
        while len(graph.stamps) < 300 and time.monotonic() < deadline:
            time.sleep(0.2)
        if (
            source == 'sim'
        ):  # the recorder subscribes to topics as it discovers them (0.25 s re-scan)
            unrecorded = set(expected)
            while unrecorded and time.monotonic() < deadline:
                unrecorded = {t for t in unrecorded if not graph.recorded(t)}
                time.sleep(0.2)
            assert not unrecorded, f'recorder never subscribed to {unrecorded}'
        assert len(graph.stamps) >= 300, launch.text()
        if source == 'sim':
            # the composed nodes are up (a slow host builds their models for seconds) and a
            # telemetry batch has had time to reach the recorder before the stop
            composed = _await_messages(graph.node, '/robot_state', deadline)
            assert composed, f'no robot_state before the deadline\n{launch.text()}'
            time.sleep(1.0)
        if source == 'sim':
            # joint_states at the simulator's status_rate (1000 Hz) in its own (sim) time.
            # Only pairs received back to back count (a drop makes a 2 ms gap): the simulated
            # stamp jitter is ~0.1 ms, so those are the pairs under 1.5 ms.
            intervals = [b - a for a, b in itertools.pairwise(graph.stamps)]
            back_to_back = [d for d in intervals if 0.0 < d < 1.5e-3]
            assert len(back_to_back) >= 50, intervals[:50]
            assert statistics.median(back_to_back) == pytest.approx(1e-3, rel=0.1)
        launch.proc.send_signal(signal.SIGINT)
        assert launch.finish(timeout=TIMEOUT) == 0
    finally:
        launch.kill_all()
    assert f"process '{first}'" in launch.text()
    if source == 'sim':
        check_bag(bag, launch.text())
    for pid in pids:
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)


def test_one_identified_yaml_reaches_every_node_that_uses_its_parameters(
    ros_env: dict[str, str], tmp_path: Path
) -> None:
    """`params:=` (a `jimi sysid` YAML) is merged by the driver (spring torque), the HypoSEA
    estimator, the centroidal controller and the torque loops (actuators), and by the
    controller and the robot state estimator (links): each reports the values it loaded on
    diagnostics (`actuator_params`, `link_params`), and each shows the file's, not the
    robot's."""
    from diagnostic_msgs.msg import DiagnosticArray
    from test_launch_e2e import Launch

    skip_unless_installed('sim_udp')
    identified = tmp_path / 'identified.yaml'
    identified.write_text(
        'actuators:\n  hip: {K_e: 23456.7, l_p: 0.00421, R_m: 1.987}\n'
        'links:\n  body: {mass: 8.123, inertia: 0.2468}\n'
    )
    actuator_keys = {  # diagnostics status name -> the value key that holds hip's parameters
        'motor_board_driver: hip': 'actuator_params',
        'hyposea_estimator: hip': 'actuator_params',
        'hyposea_torque_controller: hip': 'actuator_params',
        'centroidal_controller: controller': 'actuator_params hip',
    }
    link_keys = {
        'centroidal_controller: controller': 'link_params',
        'robot_state_estimator': 'link_params',
    }
    wanted = {(n, k) for n, k in actuator_keys.items()} | {(n, k) for n, k in link_keys.items()}
    seen: dict[tuple[str, str], str] = {}

    def on(msg: DiagnosticArray) -> None:
        for st in msg.status:
            values = {kv.key: kv.value for kv in st.values}
            for name, key in wanted:
                if st.name == name and key in values:
                    seen[(name, key)] = values[key]

    context = Context()
    rclpy.init(context=context)
    node = rclpy.create_node('params_probe', context=context)
    node.create_subscription(DiagnosticArray, '/diagnostics', on, 50)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    launch = Launch(ros_env, 'robot', 'source:=sim_udp', f'params:={identified}',
                    *private_ports(tmp_path))  # fmt: skip
    try:
        deadline = time.monotonic() + TIMEOUT
        while len(seen) < len(wanted) and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.2)
        launch.proc.send_signal(signal.SIGINT)
        assert launch.finish(timeout=TIMEOUT) == 0
    finally:
        launch.kill_all()
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    assert set(seen) == wanted, (seen, launch.text()[-3000:])
    for (name, key), summary in seen.items():
        values = dict(item.split('=') for item in summary.split())
        if key == 'link_params':
            assert (values['body.mass'], values['body.inertia']) == ('8.123', '0.2468'), (
                name, summary,
            )  # fmt: skip
            assert values['thigh.mass'] == '2.5'  # not in the file: the description's
        else:
            assert (values['K_e'], values['l_p'], values['R_m']) == (
                '23456.7', '0.00421', '1.987',
            ), (name, summary)  # fmt: skip


def test_the_hung_robot_is_excited_and_recorded_for_identification(
    ros_env: dict[str, str], tmp_path: Path
) -> None:
    """`controller:=exciter` with overrides/harness_excitation.yaml: the simulated robot hangs
    in its harness, sysid_exciter drives both joints through the torque loops, the sysid
    profile records it; the springs deflect over the ~0.5 rad identification needs, the foot
    never reaches the ground. `jimi sysid` identifies it as a robot record (the Vicon poses
    are in the bag): the HypoSEAs and the legs' links, the torso said to be unexcited (it
    hangs on the cord) and kept at its prior."""
    import subprocess
    import sys

    from rosbags.highlevel import AnyReader
    from test_launch_e2e import Launch

    from jimi_bringup.bag.typestore import workspace_typestore
    from jimi_bringup.cli.ament import share_dir
    from jimi_estimator.bag_io import read_actuator_states

    skip_unless_installed('sim')
    from test_demo_graph import _host_fast_path_us

    host_us = _host_fast_path_us()  # real time: the torque loops' capacity
    shipped = share_dir('jimi_bringup') / 'config' / 'overrides' / 'harness_excitation.yaml'
    overrides = yaml.safe_load(shipped.read_text())
    overrides['/**/sysid_exciter']['ros__parameters'].update(duration=10.0, fade=1.0)
    file = tmp_path / 'overrides.yaml'
    file.write_text(yaml.safe_dump(overrides))
    bag = tmp_path / 'bag'
    launch = Launch(ros_env, 'robot', 'source:=sim', 'controller:=exciter', 'arm:=true',
                    f'overrides:={file}', 'record:=true', 'record_profile:=sysid',
                    f'bag:={bag}')  # fmt: skip
    try:
        launch.wait_for(r'excitation done', timeout=TIMEOUT + 60.0)
        launch.proc.send_signal(signal.SIGINT)
        assert launch.finish(timeout=TIMEOUT) == 0
    finally:
        launch.kill_all()
    records = read_actuator_states(bag)
    spans = {n: float(np.ptp(records[n].spring_deflection)) for n in ('hip', 'knee')}  # [rad]
    with AnyReader([bag], default_typestore=workspace_typestore()) as reader:
        conns = [c for c in reader.connections if c.topic == '/simulator/ground_truth/robot_state']
        feet = [reader.deserialize(raw, c.msgtype).foot_z for c, _, raw in reader.messages(conns)]
    assert feet and min(feet) > 0.02  # [m] hung: the foot never reaches the ground
    out = tmp_path / 'id.yaml'
    result = subprocess.run(
        [sys.executable, '-m', 'jimi_bringup.cli.main', 'sysid', str(bag), '-o', str(out),
         '--robot', 'design', '--no-progress'],  # the simulator's robot
        capture_output=True, text=True, env=ros_env, timeout=600,
    )  # fmt: skip
    assert result.returncode == 0, (spans, result.stderr)
    assert 'rigid-body rows: harness' in result.stdout, result.stdout
    assert 'body: mass = ' in result.stderr  # the torso: not excited, the prior kept
    identified = yaml.safe_load(out.read_text())
    assert set(identified['links']) == {'body', 'thigh', 'shank'}
    from jimi_description.params import load_robot

    truth = load_robot('design')  # the simulated robot: also the prior here
    assert identified['links']['body']['mass'] == truth.body.mass
    for name in ('hip', 'knee'):
        values = identified['actuators'][name]
        assert values['K_T'] == pytest.approx(truth.actuators[name].K_T, rel=0.05), values
        assert values['R_m'] == pytest.approx(truth.actuators[name].R_m, rel=0.05), values
    if min(spans.values()) <= 0.45:  # starved torque loops track less torque on a slow host
        from test_demo_graph import _judge_capacity

        _judge_capacity([f'spring deflection spans {spans} rad (needs > 0.45)'], host_us)
