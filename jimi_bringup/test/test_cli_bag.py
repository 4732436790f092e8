"""Bag library parts without DDS: profiles, QoS mapping, type store, bag info and its errors."""

from pathlib import Path

import pytest
from rclpy.qos import (
    DurabilityPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)
from rclpy.serialization import serialize_message
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from jimi_bringup.bag import profiles, typestore
from jimi_bringup.bag.info import bag_info
from jimi_bringup.bag.player import due_offset
from jimi_bringup.bag.qos import qos_from_bag, qos_to_bag
from jimi_bringup.bag.recorder import BagRecorder, stamp_ros_distro
from jimi_bringup.cli.errors import CliError, NotABagError, OutputExistsError
from jimi_msgs.msg import ActuatorState  # type: ignore[attr-defined]

# -- profiles -------------------------------------------------------------------------------


def test_sysid_profile_selects_the_identification_topics_of_the_graph_contract() -> None:
    sysid = profiles.load_profile('sysid')
    for topic in (
        '/actuators/hip/state',
        '/actuators/knee/command',
        '/actuators/knee/estimate',
        '/joint_states',
        '/robot_state',
        '/simulator/ground_truth/robot_state',
        '/simulator/ground_truth/energy',
        '/diagnostics',
        '/vicon/body/pose',  # the robot identification's base
        '/vicon/shank/pose',
    ):
        assert sysid.matches(topic), topic
    for topic in ('/cmd_vel', '/controller/status', '/clock', '/estop'):
        assert not sysid.matches(topic), topic


def test_all_profile_matches_everything_and_unknown_profiles_are_named() -> None:
    assert profiles.load_profile('all').matches('/any/topic/at/all')
    assert {'all', 'sysid'} <= set(profiles.available_profiles())
    with pytest.raises(
        profiles.ProfileError, match=r"no record profile 'sysd'.*did you mean: sysid"
    ):
        profiles.load_profile('sysd')


@pytest.mark.parametrize(
    ('text', 'match'),
    [
        ('topics: [a', 'malformed YAML'),
        ('description: x', 'needs a "topics:" list'),
        ('topics: []', 'non-empty strings'),
        ('topics: [a, 3]', 'non-empty strings'),
    ],
)
def test_malformed_profiles_are_refused(text: str, match: str) -> None:
    with pytest.raises(profiles.ProfileError, match=match):
        profiles.parse_profile('bad', text)


def test_a_profile_file_path_can_be_given(tmp_path: Path) -> None:
    path = tmp_path / 'mine.yaml'
    path.write_text('topics: [vicon/*/pose]\n')
    prof = profiles.load_profile(str(path))
    assert prof.name == 'mine' and prof.matches('/vicon/body/pose')


# -- QoS ------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    'profile',
    [
        qos_profile_sensor_data,
        QoSProfile(depth=7),
        QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL),
    ],
)
def test_qos_survives_the_bag_metadata_round_trip(profile: QoSProfile) -> None:
    assert qos_from_bag(qos_to_bag(profile)) == profile


def test_best_effort_stays_best_effort_for_playback() -> None:
    back = qos_from_bag(qos_to_bag(qos_profile_sensor_data), depth=100)
    assert back.reliability == ReliabilityPolicy.BEST_EFFORT and back.depth == 100


# -- type store -----------------------------------------------------------------------------


def test_types_missing_from_rosbags_are_registered_from_the_ament_index(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    prefix = tmp_path / 'fake'
    marker = prefix / 'share' / 'ament_index' / 'resource_index' / 'packages'
    marker.mkdir(parents=True)
    (marker / 'fake_msgs').write_text('')
    msg_dir = prefix / 'share' / 'fake_msgs' / 'msg'
    msg_dir.mkdir(parents=True)
    (msg_dir / 'Inner.msg').write_text('float64 value  # [m]\n')
    (msg_dir / 'Outer.msg').write_text(
        'uint8 KIND_A = 1\nHeader header\nInner[] inners\nstd_msgs/String note\n'
    )
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(prefix))
    store = get_typestore(Stores.ROS2_JAZZY)
    typestore.ensure_type(store, 'fake_msgs/msg/Outer')
    assert {'fake_msgs/msg/Outer', 'fake_msgs/msg/Inner'} <= set(store.fielddefs)
    outer = store.types['fake_msgs/msg/Outer']
    inner = store.types['fake_msgs/msg/Inner']
    header = store.types['std_msgs/msg/Header']
    stamp = store.types['builtin_interfaces/msg/Time'](sec=1, nanosec=2)
    msg = outer(
        header=header(stamp=stamp, frame_id='w'),
        inners=[inner(value=1.5)],
        note=store.types['std_msgs/msg/String'](data='hi'),
    )
    raw = store.serialize_cdr(msg, 'fake_msgs/msg/Outer')
    assert store.deserialize_cdr(raw, 'fake_msgs/msg/Outer').inners[0].value == 1.5


def test_unknown_package_types_are_refused() -> None:
    store = get_typestore(Stores.ROS2_JAZZY)
    with pytest.raises(CliError, match="package 'nope_msgs' is not installed"):
        typestore.ensure_type(store, 'nope_msgs/msg/Thing')


# -- bag info -------------------------------------------------------------------------------

T0 = 1_797_000_000_000_000_000  # [ns]


def _write_bag(path: Path, n: int = 30) -> list[bytes]:
    store = typestore.workspace_typestore()
    sent = []
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection(
            '/actuators/hip/state', 'jimi_msgs/msg/ActuatorState', typestore=store
        )
        for i in range(n):
            raw = serialize_message(ActuatorState(name='hip', sequence=i, rotor_angle=0.1 * i))
            writer.write(conn, T0 + i * 10_000_000, raw)  # 100 Hz
            sent.append(raw)
    return sent


def test_bag_info_reports_topics_types_counts_and_duration(tmp_path: Path) -> None:
    bag = tmp_path / 'bag'
    _write_bag(bag, 30)
    info = bag_info(bag)
    assert info.message_count == 30 and info.storage == 'mcap'
    assert [(t.topic, t.msgtype, t.count) for t in info.topics] == [
        ('/actuators/hip/state', 'jimi_msgs/msg/ActuatorState', 30)
    ]
    assert info.duration == pytest.approx(0.29, abs=1e-6)  # 29 periods of 10 ms
    assert info.start_ns == T0 and info.size > 0
    text = info.format()
    assert 'Messages:          30' in text
    assert 'Topic: /actuators/hip/state | Type: jimi_msgs/msg/ActuatorState | Count: 30' in text
    assert f'({T0 // 10**9}.000000000)' in text


def test_recorded_bags_name_the_ros_distro_as_rosbag2_does(tmp_path: Path) -> None:
    bag = tmp_path / 'bag'
    _write_bag(bag, 3)
    assert bag_info(bag).ros_distro == 'rosbags'  # what rosbags' Writer writes
    stamp_ros_distro(bag, 'jazzy')  # the recorder does this on stop
    info = bag_info(bag)
    assert info.ros_distro == 'jazzy' and 'ROS Distro:        jazzy' in info.format()
    assert info.message_count == 3  # the rest of the metadata is intact


def test_not_a_bag_is_refused_without_a_traceback(tmp_path: Path) -> None:
    with pytest.raises(NotABagError, match='does not exist'):
        bag_info(tmp_path / 'missing')
    (tmp_path / 'plain').mkdir()
    with pytest.raises(NotABagError, match=r'no metadata\.yaml'):
        bag_info(tmp_path / 'plain')
    (tmp_path / 'file.txt').write_text('x')
    with pytest.raises(NotABagError, match='not a rosbag2 bag'):
        bag_info(tmp_path / 'file.txt')


def test_truncated_and_corrupt_bags_are_refused(tmp_path: Path) -> None:
    bag = tmp_path / 'bag'
    _write_bag(bag, 50)
    mcap = next(bag.glob('*.mcap'))
    data = mcap.read_bytes()
    mcap.write_bytes(data[: len(data) // 2])
    with pytest.raises(NotABagError, match='corrupt or truncated'):
        bag_info(bag)
    mcap.write_bytes(b'garbage' * 10)
    with pytest.raises(NotABagError, match='corrupt or truncated'):
        bag_info(bag)
    bag2 = tmp_path / 'bag2'
    _write_bag(bag2, 5)
    (bag2 / 'metadata.yaml').write_text('rosbag2_bagfile_information: {version: 9}\n')
    with pytest.raises(NotABagError, match='not a readable bag'):
        bag_info(bag2)


# -- recorder / player contracts that need no DDS ------------------------------------------


def test_recorder_refuses_an_existing_output_folder(tmp_path: Path) -> None:
    with pytest.raises(OutputExistsError, match='exists; not overwriting'):
        BagRecorder(tmp_path, ['/a'])
    with pytest.raises(CliError, match='nothing to record'):
        BagRecorder(tmp_path / 'new')
    assert not (tmp_path / 'new').exists()


def test_playback_schedule_scales_recorded_time_by_rate() -> None:
    assert due_offset(T0 + 2_000_000_000, T0, 1.0) == pytest.approx(2.0)
    assert due_offset(T0 + 2_000_000_000, T0, 4.0) == pytest.approx(0.5)
    with pytest.raises(CliError, match='must be > 0'):
        due_offset(T0, T0, 0.0)
