"""Fault tolerance: garbage on every input gives a clear error and writes nothing.

Real processes (`jimi ...` as a user runs it): a malformed parameter file given to `jimi
launch` and to a node, an out-of-range `jimi param set` on a running controller (refused with
the allowed range, the node keeps running with its old value), a truncated bag given to `jimi
bag info` and `jimi sysid` (no YAML, no report left behind).
"""

from pathlib import Path
import time

import numpy as np
import pytest

from jimi_bringup.cli.testing import run_jimi, start_jimi, stop, wait_until
from jimi_estimator.bag_io import StateSample, write_actuator_bag

MALFORMED = '/**:\n  ros__parameters:\n    rate: [1000.0\n    state_timeout: {oops\n'


def _truncated_bag(path: Path) -> Path:
    """A real ActuatorState bag whose MCAP file is cut in half (a recorder killed mid-write)."""
    rng = np.random.default_rng(1)
    rows = [StateSample(10.0 + k * 1e-3, k, *rng.normal(size=5), 24.0, 0.1) for k in range(400)]
    write_actuator_bag(path, {'knee': rows})
    mcap = next(path.glob('*.mcap'))
    data = mcap.read_bytes()
    mcap.write_bytes(data[: len(data) // 2])
    return path


@pytest.mark.e2e
def test_malformed_parameter_file_to_jimi_launch_starts_nothing(
    ros_env: dict[str, str], tmp_path: Path
) -> None:
    bad = tmp_path / 'bad.yaml'
    bad.write_text(MALFORMED)
    logs = tmp_path / 'logs'
    result = run_jimi(
        ['launch', 'robot', 'source:=sim', f'overrides:={bad}', '--log-dir', str(logs)],
        ros_env,
        timeout=120.0,
    )
    assert result.returncode == 2, result.stderr
    assert str(bad) in result.stderr
    assert 'started' not in result.stderr  # the launcher prints "started 'x' (pid N)" per process
    assert not list(logs.glob('*.log')) or all(
        'started' not in p.read_text() for p in logs.glob('*.log')
    )


@pytest.mark.e2e
def test_malformed_parameter_file_to_a_node_fails_clearly(
    ros_env: dict[str, str], tmp_path: Path
) -> None:
    bad = tmp_path / 'bad.yaml'
    bad.write_text(MALFORMED)
    result = run_jimi(
        ['run', 'jimi_control', 'centroidal_controller', '--ros-args', '--params-file', str(bad)],
        ros_env,
        timeout=120.0,
    )
    assert result.returncode != 0
    text = result.stdout + result.stderr
    assert str(bad) in text or 'yaml' in text.lower(), text[-2000:]


@pytest.mark.e2e
@pytest.mark.slow
def test_out_of_range_param_set_is_refused_and_the_node_keeps_running(
    ros_env: dict[str, str], tmp_path: Path
) -> None:
    log = tmp_path / 'n.log'
    node = start_jimi(['run', 'jimi_control', 'centroidal_controller'], ros_env, log)
    try:
        assert wait_until(
            lambda: (
                run_jimi(
                    ['param', 'get', '/centroidal_controller', 'state_timeout', '--timeout', '5'],
                    ros_env,
                ).returncode
                == 0
            ),
            timeout=90.0,
            period=0.5,
        ), (tmp_path / 'n.log').read_text()[-2000:]
        for name, value in [('state_timeout', '5.0'), ('rate', '-3.0'), ('safe_damping', '1e9')]:
            refused = run_jimi(['param', 'set', '/centroidal_controller', name, value], ros_env)
            assert refused.returncode == 1, refused.stdout
            assert f'setting {name} failed' in refused.stderr
            assert node.poll() is None
        got = run_jimi(['param', 'get', '/centroidal_controller', 'state_timeout'], ros_env)
        assert got.stdout.strip() == 'Double value is: 0.02'
        ok = run_jimi(['param', 'set', '/centroidal_controller', 'state_timeout', '0.05'], ros_env)
        assert ok.returncode == 0, ok.stderr
        time.sleep(0.5)
        assert node.poll() is None  # still alive after the refusals and the accepted set
    finally:
        assert stop(node) in (0, -2, 130), (tmp_path / 'n.log').read_text()[-2000:]


@pytest.mark.e2e
def test_truncated_bag_to_bag_info_and_sysid_writes_nothing(
    ros_env: dict[str, str], tmp_path: Path
) -> None:
    bag = _truncated_bag(tmp_path / 'cut')
    before = sorted(p.name for p in tmp_path.rglob('*'))
    info = run_jimi(['bag', 'info', str(bag)], ros_env)
    assert info.returncode != 0
    assert 'corrupt or truncated' in info.stderr
    assert 'Traceback' not in info.stderr
    out, report = tmp_path / 'identified.yaml', tmp_path / 'report.md'
    sysid = run_jimi(
        ['sysid', str(bag), '-o', str(out), '--report', str(report), '--no-progress'],
        ros_env,
        timeout=120.0,
    )
    assert sysid.returncode != 0
    assert 'Traceback' not in sysid.stderr, sysid.stderr[-2000:]
    assert str(bag) in sysid.stderr or 'truncated' in sysid.stderr or 'corrupt' in sysid.stderr
    assert not out.exists() and not report.exists()
    assert sorted(p.name for p in tmp_path.rglob('*')) == before  # nothing half-written
