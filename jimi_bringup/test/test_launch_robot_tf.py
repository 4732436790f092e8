"""`robot_tf_publisher`: robot_description, /tf_static and /tf of the estimated state, as RViz
expects them; the chain of transforms puts the foot where the state says it is."""

from collections.abc import Iterator
import math
import time
from typing import Any

import numpy as np
import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import qos_profile_sensor_data

pytest.importorskip('tf2_msgs.msg')

from diagnostic_msgs.msg import DiagnosticArray
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage

from jimi_bringup.launching.robot_tf_publisher import RobotTfPublisher
from jimi_common.qos import LATCHED
from jimi_description.params import load_robot
from jimi_msgs.msg import RobotState  # type: ignore[attr-defined]


class Graph:
    """The node under test and a client node, each in its own context (two DDS participants,
    as two processes would be), spun by hand in this thread."""

    def __init__(self, **params: Any) -> None:
        self.contexts = (Context(), Context())
        for context in self.contexts:
            rclpy.init(context=context)
        overrides = [rclpy.parameter.Parameter(k, value=v) for k, v in params.items()]
        self.node = RobotTfPublisher(context=self.contexts[0], parameter_overrides=overrides)
        self.client = rclpy.create_node('tf_client', context=self.contexts[1])
        self.executors = (
            SingleThreadedExecutor(context=self.contexts[0]),
            SingleThreadedExecutor(context=self.contexts[1]),
        )
        self.executors[0].add_node(self.node)
        self.executors[1].add_node(self.client)
        self.state_pub = self.client.create_publisher(
            RobotState, 'robot_state', qos_profile_sensor_data
        )
        self.tf: list[Any] = []
        self.client.create_subscription(TFMessage, '/tf', self.tf.append, 10)
        # best-effort states sent before discovery matched would be lost: wait for both ways
        self.spin_until(
            lambda: (
                self.state_pub.get_subscription_count() > 0
                and self.node.tf_pub.get_subscription_count() > 0
            )
        )

    def latched(self, msg_type: Any, topic: str) -> Any:
        """Subscribe late (after the node published) and return the one latched message."""
        got: list[Any] = []
        self.client.create_subscription(msg_type, topic, got.append, LATCHED)
        self.spin_until(lambda: bool(got))
        return got[0]

    def send(self, state: Any) -> None:
        """Publish one state until the node has it (the state QoS is best effort)."""
        before = self.node.counts['received']
        for _ in range(5):
            self.state_pub.publish(state)
            try:
                self.spin_until(lambda: self.node.counts['received'] > before, 1.0)
                return
            except AssertionError:
                continue
        raise AssertionError('the node never received the state')

    def spin_until(self, done: Any, timeout: float = 10.0) -> None:
        end = time.monotonic() + timeout
        while not done() and time.monotonic() < end:
            for executor in self.executors:
                executor.spin_once(timeout_sec=0.01)
        assert done(), 'timed out'

    def close(self) -> None:
        for executor in self.executors:
            executor.shutdown()
        self.client.destroy_node()
        self.node.destroy_node()
        for context in self.contexts:
            rclpy.try_shutdown(context=context)


@pytest.fixture
def graph(ros_domain_id: int, request: pytest.FixtureRequest) -> Iterator[Graph]:
    g = Graph(**getattr(request, 'param', {}))
    yield g
    g.close()


def _state(t: float, theta_s: float, theta_t: float, theta_b: float, x: float, z: float) -> Any:
    msg = RobotState()
    msg.header.frame_id = 'world'
    msg.header.stamp.sec, msg.header.stamp.nanosec = int(t), round((t % 1.0) * 1e9)
    msg.theta_shank, msg.theta_thigh, msg.theta_body = theta_s, theta_t, theta_b
    msg.foot_x, msg.foot_z = x, z
    return msg


def _matrix(t: Any) -> np.ndarray:
    """4x4 homogeneous matrix of a geometry_msgs/Transform."""
    x, y, z, w = t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w
    R = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, (t.translation.x, t.translation.y, t.translation.z)
    return T


def test_description_and_static_frames_are_latched_for_a_late_viewer(graph: Graph) -> None:
    urdf = graph.latched(String, 'robot_description').data
    assert urdf.startswith('<?xml') and '<robot' in urdf and 'name="foot"' in urdf
    static = graph.latched(TFMessage, '/tf_static').transforms
    assert [(t.header.frame_id, t.child_frame_id) for t in static] == [('shank', 'foot')]
    shank = load_robot('as_built').shank.length
    assert static[0].transform.translation.z == pytest.approx(-shank)


def test_the_tf_chain_puts_the_foot_where_the_state_says(graph: Graph) -> None:
    """Forward kinematics round trip: world -> ... -> shank (/tf) and shank -> foot
    (/tf_static) composed give the state's foot position, in the x-z plane (y = 0)."""
    static = graph.latched(TFMessage, '/tf_static').transforms
    q = (0.35, -0.2, 0.1, 0.42, 0.03)  # theta_s, theta_t, theta_b [rad], foot x, z [m]
    graph.send(_state(2.0, *q))
    graph.spin_until(lambda: bool(graph.tf))
    chain = {t.child_frame_id: t for t in graph.tf[-1].transforms + list(static)}
    assert graph.tf[-1].transforms[0].header.stamp.sec == 2  # the state's stamp, not "now"
    T = np.eye(4)
    frame = 'world'
    for child in ('base_x', 'base_z', 'body', 'thigh', 'shank', 'foot'):
        assert chain[child].header.frame_id == frame
        T = T @ _matrix(chain[child].transform)
        frame = child
    assert T[0, 3] == pytest.approx(q[3], abs=1e-9)
    assert T[2, 3] == pytest.approx(q[4], abs=1e-9)
    assert T[1, 3] == pytest.approx(0.0, abs=1e-12)
    # the shank's world pitch is the thesis' theta_s (CCW from vertical = about -y)
    shank_pitch = -math.atan2(T[0, 2], T[2, 2])  # rotation about -y [rad]
    assert shank_pitch == pytest.approx(q[0], abs=1e-9)


@pytest.mark.parametrize('graph', [{'max_rate_hz': 50.0}], indirect=True)
def test_tf_is_rate_limited_on_the_state_stamps(graph: Graph) -> None:
    graph.latched(TFMessage, '/tf_static')
    for i in range(100):  # 100 states 1 ms apart (sim or hardware stamps): 0.1 s at 50 Hz
        graph.send(_state(1.0 + i * 1e-3, 0.3, -0.2, 0.0, 0.0, 0.0))
    graph.spin_until(lambda: len(graph.tf) == graph.node.counts['published'])
    assert graph.node.counts['published'] == 5  # t = 1.00, 1.02, ..., 1.08
    # every other state throttled (a repeat of a late one has the same stamp: throttled too)
    assert graph.node.counts['throttled'] == graph.node.counts['received'] - 5 >= 95


def test_non_finite_states_are_counted_and_never_published(graph: Graph) -> None:
    reports: list[Any] = []
    graph.client.create_subscription(DiagnosticArray, 'diagnostics', reports.append, 10)
    graph.send(_state(1.0, math.nan, 0.0, 0.0, 0.0, 0.0))
    graph.send(_state(1.5, 0.3, -0.2, 0.0, math.inf, 0.0))
    graph.send(_state(2.0, 0.3, -0.2, 0.0, 0.1, 0.0))
    graph.spin_until(lambda: bool(graph.tf))
    assert graph.node.counts['non_finite'] >= 2 and graph.node.counts['published'] == 1
    bad = graph.node.counts['non_finite']  # 2, or 3 if a resent one arrived twice

    def counted(report: Any) -> bool:
        return {kv.key: kv.value for kv in report.status[0].values}['non_finite'] == str(bad)

    graph.spin_until(lambda: any(counted(r) for r in reports), timeout=5.0)
    status = next(r for r in reports if counted(r)).status[0]
    assert status.level == status.WARN and f'{bad} non-finite' in status.message
