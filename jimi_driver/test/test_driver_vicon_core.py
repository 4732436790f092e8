"""Vicon -> robot frame (backboard tilt 7.2), occlusion, staleness, ordering, sources."""

from collections import Counter
import math
import socket
import time

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from jimi_driver.board_link import DiagnosticLevel
from jimi_driver.errors import ConfigError, SourceUnavailableError
from jimi_driver.vicon_core import SourceFrame, ViconBridgeCore, make_source, parse_bodies
from jimi_hardware.vicon_frames import (
    BACKBOARD_TILT,
    ViconToWorld,
    euler_xyz,
    quaternion_xyzw,
    rot_y,
)
from jimi_hardware.vicon_stream import ViconFrame, ViconItem, encode_frame

SIN_B = 37.0 / 140.0  # sin(theta_B) = cos(acos(37/140)), from the triangle of 7.2
COS_B = math.sqrt(1.0 - SIN_B**2)


def item(name, mm, rot=(0.0, 0.0, 0.0)):
    return ViconItem(name, tuple(float(v) for v in mm), tuple(float(v) for v in rot))


def test_backboard_tilt_is_the_thesis_value():
    assert BACKBOARD_TILT == pytest.approx(0.267, abs=1e-3)  # ~0.267 rad (7.2)
    assert math.degrees(BACKBOARD_TILT) == pytest.approx(15.3, abs=0.05)
    assert math.sin(BACKBOARD_TILT) == pytest.approx(SIN_B, rel=1e-12)


@pytest.mark.parametrize(
    ('vicon_mm', 'world_m'),
    [
        ((0.0, 1000 * SIN_B, 1000 * COS_B), (0.0, 0.0, 1.0)),  # 1 m up the tilted board
        ((500.0, 0.0, 0.0), (0.5, 0.0, 0.0)),  # along the board's horizontal edge
        ((0.0, 0.0, 1000.0), (0.0, -SIN_B, COS_B)),  # plumb line: leaves the plane
        ((0.0, 1000 * COS_B, -1000 * SIN_B), (0.0, 1.0, 0.0)),  # board normal = world +y
    ],
)
def test_positions_against_hand_computed_values(vicon_mm, world_m):
    position, _ = ViconToWorld().apply(item('body', vicon_mm))
    assert position == pytest.approx(world_m, abs=1e-12)


def test_yaw_and_origin():
    # Board edge along Vicon +y (yaw = pi/2); world origin at Vicon (1, 2, 0) m.
    transform = ViconToWorld(tilt=0.0, yaw=math.pi / 2, origin=(1.0, 2.0, 0.0))
    position, _ = transform.apply(item('body', (1000.0, 2500.0, 300.0)))
    assert position == pytest.approx((0.5, 0.0, 0.3), abs=1e-12)


@pytest.mark.parametrize('theta', [-1.2, -0.3, 0.0, 0.4, 2.0])
def test_a_link_tilted_in_the_plane_has_the_thesis_angle(theta):
    # A link at thesis angle theta (CCW = rotation about world -y, RobotState.msg header),
    # seen by Vicon through the tilted board: vicon_R_body = vicon_R_world Ry(-theta).
    transform = ViconToWorld()
    vicon_R_body = transform.world_rotation.T @ rot_y(-theta)
    rx, ry, rz = Rotation.from_matrix(vicon_R_body).as_euler('XYZ')  # Vicon's Euler XYZ
    _, world_R_body = transform.apply(item('thigh', (10.0, 20.0, 30.0), (rx, ry, rz)))
    assert world_R_body == pytest.approx(rot_y(-theta), abs=1e-12)
    q = quaternion_xyzw(world_R_body)
    assert q == pytest.approx((0.0, -math.sin(theta / 2), 0.0, math.cos(theta / 2)), abs=1e-12)


def test_euler_xyz_is_intrinsic_x_then_y_then_z():
    angles = (0.3, -0.7, 1.1)
    assert euler_xyz(*angles) == pytest.approx(
        Rotation.from_euler('XYZ', angles).as_matrix(), abs=1e-14
    )


def test_quaternion_of_random_rotations():
    rng = np.random.default_rng(3)
    for q in Rotation.random(200, random_state=rng):
        mine = np.array(quaternion_xyzw(q.as_matrix()))
        ref = q.as_quat()
        ref = ref if ref[3] >= 0 else -ref
        assert mine == pytest.approx(ref, abs=1e-9)


def core(**kwargs):
    return ViconBridgeCore(parse_bodies(['body', 'thigh', 'shank'], []), ViconToWorld(), **kwargs)


def test_occluded_bodies_are_never_published_and_are_counted():
    bridge = core()
    frame = SourceFrame(
        1,
        (item('body', (1.0, 2.0, 3.0)), item('thigh', (0, 0, 0)), item('shank', (0, 0, 0))),
        None,
    )
    poses = bridge.process(frame, received=10.0)
    assert [p.body for p in poses] == ['body']
    assert bridge.stats['thigh'].occluded == 1 and bridge.stats['thigh'].published == 0


def test_unknown_bodies_are_ignored_and_counted():
    bridge = core()
    poses = bridge.process(SourceFrame(1, (item('wand', (1, 1, 1)),), None), 1.0)
    assert poses == [] and bridge.unknown == Counter({'wand': 1})
    stream = bridge.reports(1.0, Counter())[-1]
    assert stream.values['unknown_bodies'] == '1' and stream.values['unknown body wand'] == '1'


def test_stamp_is_capture_time_from_the_source_latency_or_the_parameter():
    bridge = core(latency=0.004)
    (pose,) = bridge.process(SourceFrame(1, (item('body', (1, 1, 1)),), None), 100.0)
    assert pose.stamp == pytest.approx(100.0 - 0.004)
    (pose,) = bridge.process(SourceFrame(2, (item('body', (1, 1, 1)),), 0.0071), 100.5)
    assert pose.stamp == pytest.approx(100.5 - 0.0071)


def test_old_and_repeated_frames_are_dropped_and_gaps_counted():
    bridge = core()
    body = (item('body', (1, 1, 1)),)
    assert bridge.process(SourceFrame(10, body, None), 1.0)
    assert bridge.process(SourceFrame(10, body, None), 1.0) == []
    assert bridge.process(SourceFrame(9, body, None), 1.0) == []
    assert bridge.process(SourceFrame(14, body, None), 1.0)
    assert (bridge.out_of_order, bridge.frame_gaps, bridge.frames_lost) == (2, 1, 3)


@pytest.mark.parametrize('reader', ['read', 'read_ready'])
def test_a_reader_behind_takes_the_newest_frame_and_counts_the_rest_superseded(reader):
    """A stalled host must not work through seconds of queued 500 Hz frames, each stamped at
    its late receipt: it takes the newest, and the skipped ones are counted, not lost."""
    source = make_source('tracker_udp', '127.0.0.1', 0)
    source.open()
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        target = ('127.0.0.1', source.bound_port)
        for number in range(1, 41):  # 80 ms of Vicon queued while the host was away
            mm = (float(number), 0.0, 900.0)
            sender.sendto(encode_frame(ViconFrame(number, (item('body', mm),))), target)
        sender.sendto(b'short', target)  # an undecodable newest falls back to the one before
        time.sleep(0.05)
        if reader == 'read_ready':
            source.sock.setblocking(False)
            frame = source.read_ready()
        else:
            frame = source.read(timeout=1.0)
        assert frame.frame_number == 40 and frame.superseded == 39
        assert sum(source.decode_errors.values()) == 1
        bridge = core()
        assert bridge.process(SourceFrame(1, frame.items, None), 1.0)
        (pose,) = bridge.process(frame, 1.1)
        assert pose.frame_number == 40
        assert np.linalg.norm(pose.position) == pytest.approx(np.linalg.norm([0.040, 0, 0.9]))
        assert (bridge.frames_lost, bridge.superseded) == (0, 39)
        stream = {r.name: r for r in bridge.reports(1.1, Counter())}['stream']
        assert stream.values['frames_superseded (reader behind)'] == '39'
        assert stream.values['frames_lost'] == '0'
    finally:
        sender.close()
        source.close()


def test_stale_and_never_seen_bodies_on_diagnostics():
    bridge = core(stale_timeout=0.05)
    bridge.process(SourceFrame(1, (item('body', (1, 1, 1)), item('thigh', (1, 1, 1))), None), 1.0)
    bridge.process(SourceFrame(2, (item('body', (1, 1, 1)),), None), 1.1)
    reports = {r.name: r for r in bridge.reports(1.12, Counter({'short': 2}))}
    assert reports['body'].level == DiagnosticLevel.OK
    assert reports['thigh'].level == DiagnosticLevel.WARN and reports['thigh'].message.startswith(
        'stale'
    )
    assert (
        reports['shank'].level == DiagnosticLevel.ERROR
        and reports['shank'].message == 'never seen'
    )
    assert (
        reports['stream'].level == DiagnosticLevel.OK
        and reports['stream'].values['decode error short'] == '2'
    )
    later = {r.name: r for r in bridge.reports(5.0, Counter())}
    assert later['stream'].level == DiagnosticLevel.ERROR  # no body visible at all


def test_configuration_errors_name_the_value():
    with pytest.raises(ConfigError, match='must match'):
        parse_bodies(['body', 'thigh'], ['a'])
    with pytest.raises(ConfigError, match=r'tilt = 2.0 rad is out of range'):
        ViconToWorld(tilt=2.0)
    with pytest.raises(ConfigError, match="source = 'kinect'"):
        make_source('kinect', '0.0.0.0', 0)


def test_datastream_source_without_the_optional_package_is_a_clear_error():
    try:
        import pyvicon_datastream  # noqa: F401
    except ImportError:
        with pytest.raises(SourceUnavailableError, match='pip install pyvicon-datastream'):
            make_source('datastream', '192.168.10.1', 0).open()
    else:
        pytest.skip('pyvicon-datastream is installed here')


def test_frame_period_stamps_frame_n_at_its_capture_time_on_the_node_clock():
    bridge = core(latency=0.004, frame_period=0.002)
    body = (item('body', (1, 1, 1)),)
    # frame 1 is captured at 0 s; the receipt time and any latency do not enter the stamp
    for number, received in ((1, 50.0), (2, 0.0), (3, 0.0015), (10, 1e3), (11, 7.0)):
        (pose,) = bridge.process(SourceFrame(number, body, 0.0071), received)
        assert pose.stamp == pytest.approx((number - 1) * 0.002, abs=1e-12)
        assert pose.frame_number == number
    assert bridge.frame_gaps == 1 and bridge.frames_lost == 6  # gaps still counted
    # frame_period 0 (the default) keeps receipt minus latency
    bridge = core(latency=0.004, frame_period=0.0)
    (pose,) = bridge.process(SourceFrame(5, body, None), 100.0)
    assert pose.stamp == pytest.approx(100.0 - 0.004)
    (pose,) = bridge.process(SourceFrame(6, body, 0.0071), 100.5)
    assert pose.stamp == pytest.approx(100.5 - 0.0071)


@pytest.mark.parametrize('period', [-0.001, 1.5, math.nan])
def test_frame_period_out_of_range_is_refused_by_name(period):
    with pytest.raises(
        ConfigError, match=r'frame_period = .* s is out of range: allowed \[0, 1\]'
    ):
        core(frame_period=period)


@pytest.mark.parametrize('period', [0.0, 1.0])
def test_frame_period_bounds_are_allowed(period):
    assert core(frame_period=period).frame_period == period
