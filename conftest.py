"""Shared pytest fixtures: DDS isolation for every test that touches ROS 2.

Each test that uses `ros_env` gets its own ROS_DOMAIN_ID (unique across pytest-xdist workers
and across concurrent pytest runs on the machine, via a lock file per domain), and discovery
limited to localhost, so parallel tests and CI never cross-talk.
"""

from collections.abc import Iterator
import fcntl
import os
from pathlib import Path
import tempfile

import pytest

# Fast DDS maps domain ids to UDP ports; ids 1..200 are safe with the default port mapping.
_DOMAIN_RANGE = range(1, 201)
_LOCK_DIR = Path(tempfile.gettempdir()) / 'jimi-ros-domains'


def _claim_domain() -> tuple[int, int]:
    """Claim a domain id nobody else on this machine holds; return (id, lock fd)."""
    _LOCK_DIR.mkdir(exist_ok=True)
    for domain in _DOMAIN_RANGE:
        fd = os.open(_LOCK_DIR / f'{domain}.lock', os.O_CREAT | os.O_RDWR, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            continue
        return domain, fd
    raise RuntimeError(f'no free ROS_DOMAIN_ID in {_DOMAIN_RANGE}: too many concurrent tests')


@pytest.fixture
def ros_domain_id(monkeypatch: pytest.MonkeyPatch) -> Iterator[int]:
    """A ROS domain id private to this test, exported in os.environ for child processes."""
    domain, fd = _claim_domain()
    monkeypatch.setenv('ROS_DOMAIN_ID', str(domain))
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    try:
        yield domain
    finally:
        os.close(fd)


@pytest.fixture
def ros_env(ros_domain_id: int, tmp_path: Path) -> dict[str, str]:
    """Environment for child processes of this test: private domain, logs under tmp_path."""
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(ros_domain_id)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env['ROS_LOG_DIR'] = str(tmp_path / 'ros_log')
    env['PYTHONUNBUFFERED'] = '1'
    return env
