"""`jimi topic` against live DDS traffic: pub -> echo round trip, hz, list, error cases."""

from pathlib import Path
import re
import threading
import time

import pytest
from rclpy.qos import QoSProfile
from std_msgs.msg import Float64
import yaml

from jimi_bringup.cli import conversions as conv
from jimi_bringup.cli import main
from jimi_bringup.cli.graph import CliNode
from jimi_bringup.cli.testing import run_jimi, start_jimi, stop
from jimi_msgs.msg import ActuatorCommand  # type: ignore[attr-defined]


@pytest.mark.e2e
def test_pub_then_echo_round_trip(ros_env: dict[str, str], tmp_path: Path) -> None:
    topic = '/rt/actuators/hip/command'
    echo = start_jimi(
        ['topic', 'echo', topic, '--once', '--timeout', '60'], ros_env, tmp_path / 'e.log'
    )
    values = '{name: hip, mode: 4, setpoint: -1.25, max_current: 8.0, header: {frame_id: base}}'
    pub = run_jimi(
        ['topic', 'pub', topic, 'jimi_msgs/ActuatorCommand', values, '--once', '--max-wait', '60'],
        ros_env,
        timeout=90.0,
    )
    assert pub.returncode == 0, pub.stdout + pub.stderr
    assert 'publishing #1: jimi_msgs.msg.ActuatorCommand(' in pub.stdout
    assert stop(echo, timeout=30.0) == 0  # --once: it exits by itself; stop() only waits
    text = (tmp_path / 'e.log').read_text()
    document = text.split('---')[0]
    got = conv.data_to_message(ActuatorCommand, yaml.safe_load(document))
    assert got == conv.yaml_to_message(ActuatorCommand, values)


@pytest.mark.e2e
def test_echo_field_and_hz_of_a_known_rate_publisher(
    ros_env: dict[str, str], tmp_path: Path
) -> None:
    rate = 20.0  # [Hz]
    cli = CliNode('hz_publisher')
    running = threading.Event()
    running.set()
    pub = cli.node.create_publisher(Float64, '/hz/signal', QoSProfile(depth=10))

    def publish() -> None:
        i = 0
        next_t = time.monotonic()
        while running.is_set():
            pub.publish(Float64(data=float(i)))
            i += 1
            next_t += 1.0 / rate
            time.sleep(max(0.0, next_t - time.monotonic()))

    thread = threading.Thread(target=publish, daemon=True)
    thread.start()
    try:
        hz = run_jimi(
            ['topic', 'hz', '/hz/signal', '--window', '40', '--duration', '4', '--timeout', '30'],
            ros_env,
            timeout=90.0,
        )
        echo = run_jimi(
            ['topic', 'echo', 'hz/signal', '--field', 'data', '--count', '3', '--timeout', '30'],
            ros_env,
            timeout=90.0,
        )
        listing = run_jimi(['topic', 'list', '-t', '--spin-time', '4'], ros_env)
        info = run_jimi(['topic', 'info', '/hz/signal', '-v', '--timeout', '30'], ros_env)
    finally:
        running.clear()
        thread.join()
        cli.close()
    assert hz.returncode == 0, hz.stdout + hz.stderr
    rates = [float(r) for r in re.findall(r'average rate: ([0-9.]+)', hz.stdout)]
    assert rates, hz.stdout
    # a loaded 2-core machine jitters the publisher; the mean rate stays near 20 Hz
    assert 0.6 * rate < rates[-1] < 1.4 * rate, hz.stdout
    assert re.search(r'min: [0-9.]+s max: [0-9.]+s std dev: [0-9.]+s window: \d+', hz.stdout)
    assert echo.returncode == 0, echo.stderr
    values = [float(v) for v in echo.stdout.split('---') if v.strip()]
    assert len(values) == 3 and values == sorted(values) and values[1] - values[0] == 1.0
    assert listing.returncode == 0
    assert '/hz/signal [std_msgs/msg/Float64]' in listing.stdout.splitlines()
    assert info.returncode == 0, info.stderr
    assert info.stdout.splitlines()[:3] == [
        'Type: std_msgs/msg/Float64',
        'Publisher count: 1',
        '  node /hz_publisher: reliable, volatile',
    ]


@pytest.mark.e2e
def test_unknown_topic_for_echo_and_hz_fails_after_the_bounded_wait(
    ros_domain_id: int, capsys: pytest.CaptureFixture[str]
) -> None:
    start = time.monotonic()
    assert main.main(['topic', 'echo', '/does/not/exist', '--timeout', '0.5']) == 1
    assert "topic '/does/not/exist' did not appear within 0.5 s" in capsys.readouterr().err
    assert main.main(['topic', 'hz', 'does/not/exist', '--timeout', '0.5']) == 1
    assert "'/does/not/exist' did not appear" in capsys.readouterr().err
    assert time.monotonic() - start < 30.0


@pytest.mark.parametrize(
    ('argv', 'expected'),
    [
        (['jimi_msgs/Nope', '{}'], 'jimi_msgs.msg has no Nope'),
        (['jimi_msgs/ActuatorCommand', '{mode: ['], 'malformed YAML'),
        (['jimi_msgs/ActuatorCommand', '{modes: 1}'], "unknown field 'modes'"),
        (['jimi_msgs/ActuatorCommand', '{mode: 256}'], 'out of the uint8 range'),
    ],
)
def test_pub_refuses_bad_input_before_touching_dds(
    argv: list[str], expected: str, capsys: pytest.CaptureFixture[str], ros_domain_id: int
) -> None:
    assert main.main(['topic', 'pub', '/x', *argv, '--once']) == 1
    err = capsys.readouterr().err
    assert err.startswith('jimi topic: error: ') and expected in err
