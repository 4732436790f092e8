"""The Foxglove live view: the throttle (pure) and the bridge forwarding real topics."""

import itertools
import json
from pathlib import Path
import signal
import textwrap
import time

from mcap.reader import make_reader
import pytest

from jimi_bringup.launching.errors import ResolutionError
from jimi_bringup.launching.throttle import Throttle


def test_throttle_admits_at_most_the_rate_per_key() -> None:
    throttle = Throttle(10.0)  # one per 0.1 s
    times = [i * 0.01 for i in range(100)]  # 100 Hz for 1 s
    admitted = [t for t in times if throttle.admit('a', t)]
    assert len(admitted) == 10
    assert all(b - a >= 0.1 - 1e-9 for a, b in itertools.pairwise(admitted))
    assert throttle.admit('b', 0.5)  # keys are independent


def test_throttle_rearms_when_the_clock_goes_back() -> None:
    throttle = Throttle(1.0)
    assert throttle.admit('a', 100.0)
    assert not throttle.admit('a', 100.5)
    assert throttle.admit('a', 3.0)  # simulator reset: time jumped back


@pytest.mark.parametrize('rate', [0.0, -1.0, float('nan'), 1e9])
def test_throttle_rate_range(rate: float) -> None:
    with pytest.raises(ResolutionError, match=r'max_rate_hz=.* outside the allowed range'):
        Throttle(rate)


@pytest.mark.e2e
def test_bridge_forwards_throttled_json(ros_env: dict[str, str], tmp_path: Path) -> None:
    pytest.importorskip('foxglove')
    from test_launch_e2e import Launch

    mcap_path = tmp_path / 'live.mcap'
    desc = tmp_path / 'fox.launch.yaml'
    desc.write_text(
        textwrap.dedent(f"""
        launch:
          - node: {{pkg: jimi_bringup, exec: heartbeat, name: hb,
                   param: [{{name: period, value: 0.02}}]}}
          - node:
              pkg: jimi_bringup
              exec: foxglove_bridge
              param:
                - {{name: port, value: 0}}
                - {{name: topics, value: [heartbeat]}}
                - {{name: max_rate_hz, value: 5.0}}
                - {{name: mcap_path, value: '{mcap_path}'}}
        """)
    )
    launch = Launch(ros_env, str(desc))
    try:
        launch.wait_for(r'Foxglove: connect to ws://127\.0\.0\.1:\d+')
        launch.wait_for(r'forwarding /heartbeat \(std_msgs/msg/String\)')
        time.sleep(3.0)  # ~150 heartbeats in, ~15 forwarded
        launch.proc.send_signal(signal.SIGINT)
        assert launch.finish() == 0
    finally:
        launch.kill_all()
    with mcap_path.open('rb') as f:
        messages = [(c.topic, m.log_time, json.loads(m.data)) for _, c, m in
                    make_reader(f).iter_messages()]  # fmt: skip
    assert messages, launch.text()
    beats = [(t, data) for topic, t, data in messages if topic == '/heartbeat']
    assert {topic for topic, _, _ in messages} == {'/heartbeat', '/robot_description'}
    assert beats and all(data['data'].startswith('/hb ') for _, data in beats)
    stamps = [t for t, _ in beats]
    # 50 Hz in, at most 5 Hz out: consecutive forwarded messages >= 0.2 s apart (node clock).
    assert all(b - a >= 0.2e9 - 1e6 for a, b in itertools.pairwise(stamps))


@pytest.mark.e2e
def test_bridge_without_the_sdk_says_so_and_exits_2(
    ros_env: dict[str, str], tmp_path: Path
) -> None:
    import subprocess
    import sys

    blocker = tmp_path / 'block' / 'foxglove'
    blocker.mkdir(parents=True)
    (blocker / '__init__.py').write_text("raise ImportError('foxglove blocked by the test')\n")
    env = dict(ros_env)
    env['PYTHONPATH'] = f'{blocker.parent}:{env.get("PYTHONPATH", "")}'
    result = subprocess.run(
        [
            sys.executable,
            '-c',
            'from jimi_bringup.launching.foxglove_bridge import main; raise SystemExit(main())',
        ],
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 2
    assert 'foxglove-sdk is not installed' in result.stdout
    assert 'foxglove:=false' in result.stdout


@pytest.mark.e2e
def test_bridge_sends_the_urdf_and_tf_for_the_3d_view(
    ros_env: dict[str, str], tmp_path: Path
) -> None:
    pytest.importorskip('foxglove')
    import rclpy
    from rclpy.context import Context
    from rclpy.qos import qos_profile_sensor_data
    from test_launch_e2e import Launch

    from jimi_msgs.msg import RobotState

    mcap_path = tmp_path / 'view.mcap'
    desc = tmp_path / 'view.launch.yaml'
    desc.write_text(
        textwrap.dedent(f"""
        launch:
          - node:
              pkg: jimi_bringup
              exec: foxglove_bridge
              param:
                - {{name: port, value: 0}}
                - {{name: topics, value: [robot_state]}}
                - {{name: mcap_path, value: '{mcap_path}'}}
        """)
    )
    context = Context()
    rclpy.init(context=context)
    node = rclpy.create_node('state_source', context=context)
    pub = node.create_publisher(RobotState, 'robot_state', qos_profile_sensor_data)
    launch = Launch(ros_env, str(desc))
    try:
        launch.wait_for(r"started 'foxglove_bridge'")
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline and 'forwarding /robot_state' not in launch.text():
            pub.publish(RobotState(theta_shank=0.3, theta_thigh=-0.3, foot_z=0.1))
            time.sleep(0.05)
        for _ in range(40):  # 2 s more of states
            pub.publish(RobotState(theta_shank=0.3, theta_thigh=-0.3, foot_z=0.1))
            time.sleep(0.05)
        launch.proc.send_signal(signal.SIGINT)
        assert launch.finish() == 0
    finally:
        launch.kill_all()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    with mcap_path.open('rb') as f:
        by_topic: dict[str, list[tuple[str, bytes]]] = {}
        for schema, channel, message in make_reader(f).iter_messages():
            by_topic.setdefault(channel.topic, []).append((schema.name, message.data))
    assert by_topic.get('/robot_state'), launch.text()
    tf = by_topic['/tf']
    assert len(tf) == len(by_topic['/robot_state'])  # one set of frames per forwarded state
    assert {name for name, _ in tf} == {'foxglove.FrameTransforms'}
    urdf = json.loads(by_topic['/robot_description'][0][1])['data']
    assert urdf.startswith('<?xml') and '<joint name="knee" type="revolute">' in urdf
