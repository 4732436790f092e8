"""Helpers for tests that drive ``jimi`` as a user would: child processes, bounded waits."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
import signal
import subprocess
import sys
import time


def jimi_argv(*args: str) -> list[str]:
    """The argv of ``jimi <args>`` with this interpreter (immune to a rebuild of install/)."""
    return [sys.executable, '-m', 'jimi_bringup.cli.main', *args]


def start_jimi(args: list[str], env: Mapping[str, str], log: Path) -> subprocess.Popen[bytes]:
    """Start ``jimi <args>`` with stdout+stderr to ``log``."""
    with log.open('wb') as out:
        return subprocess.Popen(
            jimi_argv(*args), stdout=out, stderr=subprocess.STDOUT, env=dict(env)
        )


def run_jimi(
    args: list[str], env: Mapping[str, str], timeout: float = 60.0
) -> subprocess.CompletedProcess[str]:
    """Run ``jimi <args>`` to completion; text output."""
    return subprocess.run(
        jimi_argv(*args),
        env=dict(env),
        capture_output=True,
        text=True,
        timeout=timeout,
        check=False,
    )


def wait_until(predicate: Callable[[], bool], timeout: float, period: float = 0.05) -> bool:
    """Poll ``predicate`` until it is true or ``timeout`` [s] passed; its last value."""
    deadline = time.monotonic() + timeout
    while True:
        if predicate():
            return True
        if time.monotonic() > deadline:
            return False
        time.sleep(period)


def stop(proc: subprocess.Popen[bytes], sig: int = signal.SIGINT, timeout: float = 20.0) -> int:
    """Send ``sig``, wait for the exit code (kill after ``timeout`` s and return -9)."""
    if proc.poll() is None:
        proc.send_signal(sig)
    try:
        return proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        return -9
