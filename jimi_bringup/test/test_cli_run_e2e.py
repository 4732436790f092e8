"""`jimi run` starts two nodes that exchange jimi_msgs as processes; `jimi demo` hops."""

import json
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
def test_jimi_demo_hops_records_and_writes_its_summary(
    ros_env: dict[str, str], tmp_path: Path
) -> None:
    # The graph part binds the fixed UDP ports of boards_sim.yaml, so it is not run here in
    # parallel with other tests (test_launch_robot_e2e covers source:=sim_udp on free ports).
    out = tmp_path / 'demo'
    args = ['demo', '-o', str(out), '--in-place', '2.5', '--forward', '1.5', '--skip-graph']
    result = run_jimi(args, ros_env, 300.0)
    assert result.returncode == 0, result.stdout + result.stderr
    summary = json.loads((out / 'summary.json').read_text())['hopping']
    assert summary['falls'] == 0 and summary['hops'] >= 4
    assert 0.05 < summary['mean_apex_height_m'] < 0.15  # default apex command 10 cm
    assert (out / 'dashboard.png').stat().st_size > 10_000
    info = run_jimi(['bag', 'info', str(out / 'hopping')], ros_env)
    count = summary['messages_recorded']['/controller/status']
    assert 'Type: jimi_msgs/msg/ControllerStatus' in info.stdout
    assert f'Count: {count}' in info.stdout
    assert f'demo: summary {out / "summary.json"}' in result.stdout


def test_run_of_an_unknown_executable_fails_with_close_matches(ros_env: dict[str, str]) -> None:
    result = run_jimi(['run', 'jimi_bringup', 'listner'], ros_env)
    assert result.returncode == 1
    assert "no executable 'listner' (did you mean: listener?)" in result.stderr
    result = run_jimi(['run', 'jimi_bringupp', 'listener'], ros_env)
    assert result.returncode == 1 and 'did you mean: jimi_bringup' in result.stderr
