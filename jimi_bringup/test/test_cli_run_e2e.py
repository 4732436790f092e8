"""Two nodes started as separate processes through `jimi run` exchange jimi_msgs; `jimi demo`."""

from pathlib import Path
import re
import signal

import pytest

from jimi_bringup.cli.testing import run_jimi, start_jimi, stop, wait_until


@pytest.mark.e2e
def test_talker_and_listener_processes_exchange_actuator_states(
    ros_env: dict[str, str], tmp_path: Path
) -> None:
    count = 15
    listener_log, talker_log = tmp_path / 'listener.log', tmp_path / 'talker.log'
    listener = start_jimi(['run', 'jimi_bringup', 'listener'], ros_env, listener_log)
    talker = start_jimi(
        [
            'run',
            'jimi_bringup',
            'talker',
            '--ros-args',
            '-p',
            'rate:=30.0',
            '-p',
            f'count:={count}',
            '-p',
            'wait_subscribers:=1',
            '-p',
            'actuator:=hip',
        ],
        ros_env,
        talker_log,
    )
    try:
        heard = wait_until(
            lambda: listener_log.read_text().count('heard hip seq') >= count, timeout=60.0
        )
    finally:
        # SIGINT reaches the node itself (jimi run execs it): both exit cleanly
        codes = (stop(talker, signal.SIGINT), stop(listener, signal.SIGINT))
    text = listener_log.read_text()
    assert heard, text + talker_log.read_text()
    seqs = [int(s) for s in re.findall(r'heard hip seq (\d+)', text)]
    assert seqs == list(range(count))  # every message, in order, and no more than `count`
    assert 'INCONSISTENT' not in text  # theta_j == (theta_r / G_er - theta_e) / G_je held
    assert codes == (0, 0), text


@pytest.mark.e2e
def test_jimi_demo_sends_receives_and_records_the_same_messages(
    ros_env: dict[str, str], tmp_path: Path
) -> None:
    bag = tmp_path / 'demo'
    result = run_jimi(['demo', '-o', str(bag), '--duration', '2', '--rate', '25'], ros_env, 120.0)
    assert result.returncode == 0, result.stdout + result.stderr
    assert 'demo: sent 50, received 50, recorded 50 (gaps 0, inconsistent 0)' in result.stdout
    info = run_jimi(['bag', 'info', str(bag)], ros_env)
    assert 'Type: jimi_msgs/msg/ActuatorState' in info.stdout and 'Count: 50' in info.stdout


def test_run_of_an_unknown_executable_fails_with_close_matches(ros_env: dict[str, str]) -> None:
    result = run_jimi(['run', 'jimi_bringup', 'listner'], ros_env)
    assert result.returncode == 1
    assert "no executable 'listner' (did you mean: listener?)" in result.stderr
    result = run_jimi(['run', 'jimi_bringupp', 'listener'], ros_env)
    assert result.returncode == 1 and 'did you mean: jimi_bringup' in result.stderr
