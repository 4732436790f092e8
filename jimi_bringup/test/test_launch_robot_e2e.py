"""`jimi launch robot` with the real nodes: every topic of the contract appears with its type,
the sensor streams run at their configured rates (in the time of their own stamps, so a slow
machine does not fail it), and Ctrl-C stops the whole graph.
"""

from collections.abc import Iterator
import itertools
import os
import signal
import statistics
import threading
import time

import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState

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


# source:=sim_udp: the driver and the bridge publish the same topics (wall-clock time, no
# /clock); the board emulator publishes its ground truth.
UDP_TOPICS = {t: ty for t, ty in SIM_TOPICS.items() if t != '/clock'} | {
    '/board_emulator/ground_truth/robot_state': 'jimi_msgs/msg/RobotState',
}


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
        self.node.create_subscription(
            JointState, '/joint_states', self._on_joints, qos_profile_sensor_data
        )
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.thread.start()

    def _on_joints(self, msg: JointState) -> None:
        self.stamps.append(msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9)

    def topics(self) -> dict[str, list[str]]:
        return dict(self.node.get_topic_names_and_types())

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


@pytest.fixture
def graph(ros_env: dict[str, str]) -> Iterator[Graph]:
    g = Graph()
    yield g
    g.close()


@pytest.mark.parametrize('source', ['sim', 'sim_udp'])
def test_robot_brings_up_the_whole_topic_graph(
    ros_env: dict[str, str], graph: Graph, source: str
) -> None:
    from test_launch_e2e import Launch

    skip_unless_installed(source)
    expected = SIM_TOPICS if source == 'sim' else UDP_TOPICS
    first = 'simulator' if source == 'sim' else 'board_emulator'
    launch = Launch(ros_env, 'robot', f'source:={source}')
    try:
        pids = [launch.pid_of(n) for n in (first, 'centroidal_controller')]
        deadline = time.monotonic() + TIMEOUT
        missing: dict[str, str] = dict(expected)
        while missing and time.monotonic() < deadline:
            topics = graph.topics()
            missing = {t: ty for t, ty in expected.items() if ty not in topics.get(t, [])}
            time.sleep(0.5)
        assert not missing, f'topics never appeared: {missing}\n{launch.text()}'
        while len(graph.stamps) < 300 and time.monotonic() < deadline:
            time.sleep(0.2)
        assert len(graph.stamps) >= 300, launch.text()
        if source == 'sim':
            # joint_states at the simulator's status_rate (1000 Hz) in its own (sim) time: the
            # median stamp interval is robust to messages the loaded machine drops.
            intervals = [b - a for a, b in itertools.pairwise(graph.stamps)]
            assert statistics.median(intervals) == pytest.approx(1e-3, rel=0.1)
        launch.proc.send_signal(signal.SIGINT)
        assert launch.finish(timeout=TIMEOUT) == 0
    finally:
        launch.kill_all()
    assert f"process '{first}'" in launch.text()
    for pid in pids:
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)
