"""Real-time scheduling from the environment (jimi_common.realtime, executor.run_node).

Entering SCHED_FIFO is tried in a child process: the test process itself stays normal."""

import os
import subprocess
import sys
import textwrap

import pytest

from jimi_common import executor, realtime


@pytest.mark.parametrize('text', ['100', '-3', '50.5', 'fifo'])
def test_a_malformed_priority_names_the_variable_and_the_range(text: str) -> None:
    allowed = r"JIMI_REALTIME_PRIORITY='.*': allowed an integer 0\.\.99"
    with pytest.raises(ValueError, match=allowed):
        realtime.requested({realtime.ENV_PRIORITY: text})


def test_no_priority_asked_leaves_the_scheduling_alone() -> None:
    assert realtime.requested({}) == 0
    assert realtime.requested({realtime.ENV_PRIORITY: ' '}) == 0
    assert realtime.enter(0) == 'normal'
    assert os.sched_getscheduler(0) != os.SCHED_FIFO


def test_entering_switches_every_thread_or_says_why_not() -> None:
    """Threads that exist before `enter` are switched; a thread started after inherits."""
    child = textwrap.dedent(
        """
        import os, threading
        from jimi_common import realtime
        stop = threading.Event()
        before = threading.Thread(target=stop.wait)
        before.start()
        outcome = realtime.enter(10)
        # every thread there is now (a joined thread may linger in /proc: none is started yet)
        tids = [int(t) for t in os.listdir('/proc/self/task')]
        fifo = all(os.sched_getscheduler(t) == os.SCHED_FIFO for t in tids)
        seen = []
        after = threading.Thread(target=lambda: seen.append(realtime.policy()))
        after.start(); after.join()
        print(outcome, '|', fifo and len(tids) >= 2, '|', seen[0])
        stop.set(); before.join()
        """
    )
    out = subprocess.run(
        [sys.executable, '-c', child], capture_output=True, text=True, timeout=60, check=True
    ).stdout.strip()
    outcome, fifo, later = (part.strip() for part in out.split('|'))
    if outcome.startswith('normal (SCHED_FIFO 10 refused'):
        pytest.skip(f'this machine refuses SCHED_FIFO: {outcome}')
    assert outcome.startswith('SCHED_FIFO 10 (') and fifo == 'True', out
    assert later == 'SCHED_FIFO 10'  # inherited by a thread started afterwards


def test_a_node_with_a_malformed_priority_exits_2_before_starting(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setenv(realtime.ENV_PRIORITY, 'max')
    built = []
    code = executor.run_node(lambda: built.append(1), name='probe')
    assert code == 2 and not built
    assert "probe: error: JIMI_REALTIME_PRIORITY='max'" in capsys.readouterr().out
