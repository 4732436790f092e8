"""`jimi bag record` of live traffic -> `jimi bag info` -> read back with rosbags and mcap ->
`jimi bag play`: every message present and equal to what was published.

Publishers live in this test process (a private rclpy context); the recorders and the player
are `jimi` child processes in the test's private ROS domain.
"""

from pathlib import Path
import signal
import threading
import time
from typing import Any

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
import pytest
from rclpy.qos import DurabilityPolicy, QoSProfile, qos_profile_sensor_data
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool

from jimi_bringup.bag.player import BagPlayer
from jimi_bringup.bag.recorder import BagRecorder
from jimi_bringup.bag.typestore import workspace_typestore
from jimi_bringup.cli.graph import CliNode
from jimi_bringup.cli.testing import run_jimi, start_jimi, stop, wait_until
from jimi_msgs.msg import ActuatorState  # type: ignore[attr-defined]

N = 40
STATE, JOINTS = '/rec/actuator_state', '/rec/joint_states'


def _states() -> list[Any]:
    msgs = []
    for i in range(N):
        msg = ActuatorState(name='hip', board_id=3, sequence=1000 + i, rotor_angle=0.01 * i)
        msg.header.stamp.sec, msg.header.stamp.nanosec = 100 + i, 7 * i
        msg.spring_deflection, msg.joint_angle = -0.002 * i, 0.5 - 0.001 * i
        msg.fault_flags = i % 3
        msgs.append(msg)
    return msgs


def _joints() -> list[Any]:
    return [
        JointState(name=['hip', 'knee'], position=[0.1 * i, -0.1 * i], velocity=[1.0, 2.0 * i])
        for i in range(N)
    ]


def _by_topic(bag: Path) -> dict[str, list[bytes]]:
    out: dict[str, list[bytes]] = {}
    with AnyReader([bag], default_typestore=get_typestore(Stores.EMPTY)) as reader:
        for conn, _stamp, raw in reader.messages():
            out.setdefault(conn.topic, []).append(bytes(raw))
            decoded = reader.deserialize(raw, conn.msgtype)  # from the embedded definitions
            assert decoded.__msgtype__ == conn.msgtype
    return out


@pytest.mark.e2e
def test_record_info_read_back_and_play(ros_env: dict[str, str], tmp_path: Path) -> None:
    bag, bag_all = tmp_path / 'bag', tmp_path / 'bag_all'
    named = start_jimi(
        ['bag', 'record', '-o', str(bag), STATE, JOINTS], ros_env, tmp_path / 'r1.log'
    )
    every = start_jimi(['bag', 'record', '-o', str(bag_all), '-a'], ros_env, tmp_path / 'r2.log')
    states, joints = _states(), _joints()
    cli = CliNode('bag_e2e_publisher')
    try:
        # the topics appear only now, after both recorders started (graph re-scan)
        pub_s = cli.node.create_publisher(ActuatorState, STATE, QoSProfile(depth=100))
        pub_j = cli.node.create_publisher(JointState, JOINTS, qos_profile_sensor_data)
        assert wait_until(
            lambda: pub_s.get_subscription_count() >= 2 and pub_j.get_subscription_count() >= 2,
            timeout=60.0,
        ), (tmp_path / 'r1.log').read_text() + (tmp_path / 'r2.log').read_text()
        time.sleep(0.5)  # best-effort: let the readers finish matching
        for s, j in zip(states, joints, strict=True):
            pub_s.publish(s)
            pub_j.publish(j)
            time.sleep(0.01)
        time.sleep(1.5)
    finally:
        cli.close()
    assert stop(named, signal.SIGINT) == 0
    assert stop(every, signal.SIGTERM) == 0  # SIGTERM closes the bag cleanly too
    report = (tmp_path / 'r1.log').read_text()
    assert f'{STATE}' in report and f'total: {2 * N} written, 0 known lost' in report, report

    info = run_jimi(['bag', 'info', str(bag)], ros_env)
    assert info.returncode == 0, info.stderr
    assert f'Messages:          {2 * N}' in info.stdout
    assert f'Type: jimi_msgs/msg/ActuatorState | Count: {N}' in info.stdout
    assert f'Type: sensor_msgs/msg/JointState  | Count: {N}' in info.stdout

    # rosbags: bytes identical to what rclpy serialized, definitions embedded and usable
    recorded = _by_topic(bag)
    assert [deserialize_message(r, ActuatorState) for r in recorded[STATE]] == states
    assert [deserialize_message(r, JointState) for r in recorded[JOINTS]] == joints
    assert recorded[STATE] == [serialize_message(m) for m in states]
    recorded_all = _by_topic(bag_all)
    assert recorded_all[STATE] == recorded[STATE] and recorded_all[JOINTS] == recorded[JOINTS]

    # mcap + mcap-ros2-support: decoded from the MCAP schemas alone
    mcap_file = next(bag.glob('*.mcap'))
    with mcap_file.open('rb') as f:
        decoded = [
            (channel.topic, schema.name, msg)
            for schema, channel, _m, msg in make_reader(
                f, decoder_factories=[DecoderFactory()]
            ).iter_decoded_messages()
        ]
    got = [m for topic, name, m in decoded if topic == STATE]
    assert {name for topic, name, _ in decoded if topic == STATE} == {
        'jimi_msgs/msg/ActuatorState'
    }
    assert [(m.name, m.board_id, m.sequence, m.rotor_angle, m.joint_angle) for m in got] == [
        (s.name, s.board_id, s.sequence, s.rotor_angle, s.joint_angle) for s in states
    ]
    assert [(m.header.stamp.sec, m.header.stamp.nanosec) for m in got] == [
        (s.header.stamp.sec, s.header.stamp.nanosec) for s in states
    ]
    got_j = [m for topic, _n, m in decoded if topic == JOINTS]
    assert [list(m.position) for m in got_j] == [list(j.position) for j in joints]

    # play back at twice the speed with /clock; a subscriber gets every message, in order
    received: list[Any] = []
    clocks: list[int] = []
    lock = threading.Lock()
    cli = CliNode('bag_e2e_subscriber')
    try:

        def on_state(msg: Any) -> None:
            with lock:
                received.append(msg)

        def on_clock(msg: Any) -> None:
            with lock:
                clocks.append(msg.clock.sec * 10**9 + msg.clock.nanosec)

        cli.node.create_subscription(ActuatorState, STATE, on_state, QoSProfile(depth=100))
        cli.node.create_subscription(Clock, '/clock', on_clock, QoSProfile(depth=100))
        played = run_jimi(
            [
                'bag',
                'play',
                str(bag),
                '--rate',
                '2',
                '--clock',
                '100',
                '--topics',
                STATE,
                '--wait-subscribers',
                '30',
            ],
            ros_env,
            timeout=120.0,
        )
        assert played.returncode == 0, played.stdout + played.stderr
        assert f'played {STATE}: {N} messages' in played.stdout
        assert wait_until(lambda: len(received) >= N, timeout=10.0)
    finally:
        cli.close()
    assert received == states
    assert clocks and clocks == sorted(clocks)  # bag time never runs backwards
    with AnyReader([bag]) as reader:
        assert reader.start_time <= clocks[0] and clocks[-1] <= reader.end_time


@pytest.mark.e2e
def test_bag_cli_errors_exit_non_zero_with_the_reason(
    ros_env: dict[str, str], tmp_path: Path
) -> None:
    exists = tmp_path / 'exists'
    exists.mkdir()
    result = run_jimi(['bag', 'record', '-o', str(exists), '/a'], ros_env)
    assert result.returncode != 0
    assert 'exists; not overwriting' in result.stderr and 'Traceback' not in result.stderr
    result = run_jimi(['bag', 'info', str(exists)], ros_env)
    assert result.returncode != 0 and 'is not a rosbag2 bag' in result.stderr
    assert 'Traceback' not in result.stderr
    result = run_jimi(['bag', 'play', str(tmp_path / 'nothing')], ros_env)
    assert result.returncode != 0 and 'does not exist' in result.stderr
    result = run_jimi(['bag', 'record', '-o', str(tmp_path / 'x'), '--profile', 'sysd'], ros_env)
    assert result.returncode != 0 and 'did you mean: sysid' in result.stderr


@pytest.mark.e2e
def test_player_loops_and_filters_topics(ros_domain_id: int, tmp_path: Path) -> None:
    bag = tmp_path / 'loop'
    store = workspace_typestore()
    states = _states()[:5]
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection(STATE, 'jimi_msgs/msg/ActuatorState', typestore=store)
        other = writer.add_connection('/rec/other', 'jimi_msgs/msg/ActuatorState', typestore=store)
        for i, msg in enumerate(states):
            writer.write(conn, 10**18 + i * 20_000_000, serialize_message(msg))  # 50 Hz
            writer.write(other, 10**18 + i * 20_000_000 + 1, serialize_message(msg))
    received: list[Any] = []
    cli = CliNode('loop_subscriber')
    cli.node.create_subscription(ActuatorState, STATE, received.append, QoSProfile(depth=100))
    player = BagPlayer(bag, rate=1.0, topics=[STATE], loop=True, wait_subscribers=30.0)
    thread = threading.Thread(target=lambda: summaries.append(player.run()), daemon=True)
    summaries: list[Any] = []
    try:
        thread.start()
        assert wait_until(lambda: len(received) >= 3 * len(states), timeout=60.0)
        player.stop()
        thread.join(timeout=30.0)
    finally:
        player.stop()
        cli.close()
    summary = summaries[0]
    assert summary.loops >= 2 and '/rec/other' not in summary.published
    assert received[: 3 * len(states)] == states * 3  # the bag again and again, in order


@pytest.mark.e2e
def test_record_gets_latched_messages_and_names_topics_that_never_appeared(
    ros_env: dict[str, str], tmp_path: Path
) -> None:
    cli = CliNode('latched_publisher')
    try:
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        cli.node.create_publisher(Bool, '/estop', latched).publish(Bool(data=True))
        bag = tmp_path / 'latched'
        result = run_jimi(
            ['bag', 'record', '-o', str(bag), 'estop', '/never/there', '--duration', '4'],
            ros_env,
            timeout=90.0,
        )
    finally:
        cli.close()
    assert result.returncode == 0, result.stdout + result.stderr
    assert 'reliable transient_local' in result.stdout  # matched the latched publisher
    assert 'never appeared: /never/there' in result.stdout
    recorded = _by_topic(bag)
    assert [deserialize_message(r, Bool) for r in recorded['/estop']] == [Bool(data=True)]


@pytest.mark.e2e
def test_a_write_failure_stops_recording_and_is_reported(
    ros_domain_id: int, tmp_path: Path
) -> None:
    recorder = BagRecorder(tmp_path / 'full', ['/fail/state'])
    recorder.start()
    cli = CliNode('failing_disk_publisher')
    try:
        pub = cli.node.create_publisher(ActuatorState, '/fail/state', QoSProfile(depth=10))
        assert wait_until(lambda: pub.get_subscription_count() >= 1, timeout=60.0)
        pub.publish(ActuatorState(sequence=1))
        assert wait_until(lambda: recorder.summary.written == 1, timeout=30.0)

        def disk_full(*_: Any) -> None:
            raise OSError(28, 'No space left on device')

        assert recorder._writer is not None
        recorder._writer.write = disk_full  # type: ignore[method-assign]
        for i in range(3):
            pub.publish(ActuatorState(sequence=2 + i))
        record = recorder.summary.topics['/fail/state']
        assert wait_until(lambda: record.not_written == 3, timeout=30.0)
    finally:
        cli.close()
        summary = recorder.stop()
    assert 'No space left on device' in summary.failure and record.written == 1
    assert 'FAILED: writing /fail/state failed' in summary.format()
    assert '3 received not written' in summary.format()


@pytest.mark.e2e
def test_recorder_counts_an_incompatible_publisher_from_the_polled_qos_events(
    ros_domain_id: int, tmp_path: Path
) -> None:
    # The recorder spins on the EventsExecutor, which delivers no QoS events: they are polled
    # (bag/qos_events.py). A reliable recording of a best-effort publisher is counted, the
    # compatible topic beside it is recorded whole.
    recorder = BagRecorder(
        tmp_path / 'qos', ['/qos/best_effort', '/qos/reliable'], qos='reliable', rescan_period=0.05
    )
    recorder.start()
    cli = CliNode('qos_publisher')
    try:
        unmatched = cli.node.create_publisher(
            ActuatorState, '/qos/best_effort', qos_profile_sensor_data
        )
        matched = cli.node.create_publisher(ActuatorState, '/qos/reliable', QoSProfile(depth=50))
        assert wait_until(lambda: matched.get_subscription_count() >= 1, timeout=60.0)
        for i in range(20):
            unmatched.publish(ActuatorState(sequence=i + 1))
            matched.publish(ActuatorState(sequence=i + 1))
        assert wait_until(lambda: recorder.summary.written == 20, timeout=30.0)
        record = recorder.summary.topics
        assert wait_until(
            lambda: '/qos/best_effort' in record and record['/qos/best_effort'].incompatible_qos,
            timeout=30.0,
        )
        assert unmatched.get_subscription_count() == 0  # the middleware did not match it
    finally:
        cli.close()
        summary = recorder.stop()
    assert summary.topics['/qos/best_effort'].incompatible_qos == 1
    assert summary.topics['/qos/best_effort'].written == 0
    assert summary.topics['/qos/reliable'].written == 20 and summary.lost == 0
    assert 'incompatible QoS pubs: 1' in summary.format()
