"""vicon_bridge node in a private context, fed a real Tracker UDP stream on loopback."""

import math
import socket
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data

from jimi_driver.errors import SourceUnavailableError
from jimi_driver.vicon_bridge import ViconBridge
from jimi_hardware.vicon_stream import ViconFrame, ViconItem, encode_frame

SIN_B = 37.0 / 140.0
COS_B = math.sqrt(1.0 - SIN_B**2)


def wait_for(predicate, timeout: float = 10.0) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(0.01)
    return predicate()


def test_bridge_publishes_visible_bodies_in_the_robot_frame(ros_domain_id: int):
    context = rclpy.context.Context()
    rclpy.init(context=context)
    node = ViconBridge(
        context=context,
        parameter_overrides=[
            Parameter('address', value='127.0.0.1'),
            Parameter('port', value=0),
            Parameter('diagnostics_period', value=0.1),
            Parameter('latency', value=0.003),
        ],
    )
    probe = rclpy.create_node('probe', context=context)
    poses: dict[str, list[PoseStamped]] = {'body': [], 'thigh': [], 'shank': []}
    diags: list[DiagnosticArray] = []
    for body, received in poses.items():
        probe.create_subscription(
            PoseStamped, f'vicon/{body}/pose', received.append, qos_profile_sensor_data
        )
    probe.create_subscription(DiagnosticArray, 'diagnostics', diags.append, 10)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    executor.add_node(probe)
    thread = threading.Thread(target=executor.spin, daemon=True)
    thread.start()
    tracker = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        port = node.source.bound_port  # type: ignore[attr-defined]
        # body 1 m up the tilted board, thigh occluded (all-zero pose), an unknown wand
        items = (
            ViconItem('body', (250.0, 1000 * SIN_B, 1000 * COS_B), (0.0, 0.0, 0.0)),
            ViconItem('thigh', (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)),
            ViconItem('wand', (1.0, 2.0, 3.0), (0.0, 0.0, 0.0)),
        )

        def send_frames() -> bool:
            for k in range(5):
                frame = ViconFrame(int(time.monotonic() * 500) + k, items)
                tracker.sendto(encode_frame(frame, pad_to=256), ('127.0.0.1', port))
            tracker.sendto(b'\x01\x02', ('127.0.0.1', port))  # undecodable
            return bool(poses['body']) and len(diags) > 3

        assert wait_for(send_frames)
        pose = poses['body'][-1]
        assert pose.header.frame_id == 'world'
        p = pose.pose.position
        assert (p.x, p.y, p.z) == pytest.approx((0.25, 0.0, 1.0), abs=1e-9)
        q = pose.pose.orientation
        # a body aligned with Vicon (z plumb) is tilted by +theta_B about world x: its z axis
        # is the plumb line (0, -sin theta_B, cos theta_B) of the position test
        theta_b = math.asin(SIN_B)
        assert (q.x, q.y, q.z, q.w) == pytest.approx(
            (math.sin(theta_b / 2), 0.0, 0.0, math.cos(theta_b / 2)), abs=1e-9
        )
        assert not poses['thigh'] and not poses['shank']  # occluded / absent: never a zero pose
        status = {s.name.split(': ')[-1]: s for s in diags[-1].status}
        values = {kv.key: kv.value for kv in status['stream'].values}
        assert int(values['unknown body wand']) > 0 and int(values['decode error short']) > 0
        thigh = {kv.key: kv.value for kv in status['thigh'].values}
        assert int(thigh['occluded_frames']) > 0 and status['thigh'].message == 'never seen'
    finally:
        tracker.close()
        executor.shutdown(timeout_sec=2.0)
        node.destroy_node()
        probe.destroy_node()
        rclpy.shutdown(context=context)
        thread.join(timeout=5.0)


def test_datastream_source_is_refused_clearly_when_the_sdk_is_missing(ros_domain_id: int):
    pytest.importorskip('rclpy')
    try:
        import pyvicon_datastream  # noqa: F401
    except ImportError:
        pass
    else:
        pytest.skip('pyvicon-datastream is installed here')
    context = rclpy.context.Context()
    rclpy.init(context=context)
    try:
        with pytest.raises(SourceUnavailableError, match='pyvicon-datastream'):
            ViconBridge(
                context=context, parameter_overrides=[Parameter('source', value='datastream')]
            )
    finally:
        rclpy.shutdown(context=context)
