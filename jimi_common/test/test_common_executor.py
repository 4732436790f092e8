"""The suite's executor: chosen by JIMI_EXECUTOR, runs callbacks, ends cleanly on Ctrl-C."""

import signal
import subprocess
import sys
import time

import pytest

from jimi_common.executor import EXECUTORS, executor_kind

CHILD = """
import rclpy
from rclpy.executors import ExternalShutdownException
from std_msgs.msg import Int32
from jimi_common.executor import spin
rclpy.init()
node = rclpy.create_node('executor_probe')
pub = node.create_publisher(Int32, 'probe', 10)
seen = []
node.create_subscription(Int32, 'probe', lambda m: seen.append(m.data), 10)
ticks = []
node.create_timer(0.001, lambda: (ticks.append(1), pub.publish(Int32(data=len(ticks)))))
node.create_timer(0.2, lambda: print('running', flush=True) if len(ticks) == 200 else None)
try:
    spin(node)
except (KeyboardInterrupt, ExternalShutdownException):  # what every node's main catches
    pass
print(f'done ticks={len(ticks)} seen={len(seen)}', flush=True)
node.destroy_node()
rclpy.try_shutdown()
"""


def test_executor_kind_defaults_to_events_and_refuses_unknown_names():
    assert executor_kind({}) == 'events'
    assert executor_kind({'JIMI_EXECUTOR': ' Single '}) == 'single'
    with pytest.raises(ValueError, match=r"JIMI_EXECUTOR='fast'.*allowed"):
        executor_kind({'JIMI_EXECUTOR': 'fast'})


@pytest.mark.parametrize('kind', EXECUTORS)
def test_spin_runs_timers_and_subscriptions_and_ends_on_sigint(kind, ros_env):
    env = dict(ros_env, JIMI_EXECUTOR=kind)
    proc = subprocess.Popen(
        [sys.executable, '-c', CHILD],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    time.sleep(3.0)  # 1 kHz timer for ~2 s after start-up
    proc.send_signal(signal.SIGINT)
    out, _ = proc.communicate(timeout=20)
    assert proc.returncode == 0, out
    assert 'Traceback' not in out and 'FATAL' not in out, out  # ended between callbacks
    done = [line for line in out.splitlines() if line.startswith('done')]
    assert done, out
    ticks, seen = (int(part.split('=')[1]) for part in done[0].split()[1:])
    assert ticks > 500, out  # the timer ran at (roughly) its 1 kHz
    assert seen > 0.5 * ticks, out  # and the subscription got the messages it published


RUN_NODE_CHILD = """
import rclpy
from jimi_common.executor import run_node

def refused():
    raise ValueError('rate = -1 Hz is out of range: allowed (0, 1000]')

code = run_node(refused, [], refuse=(ValueError,), name='some_node')
print('exit', code, 'ok' if not rclpy.ok() else 'still up', flush=True)
code = run_node(lambda: rclpy.create_node('quitter'), [])  # spins until SIGINT
print('exit', code, flush=True)
"""


def test_run_node_refuses_bad_construction_with_exit_2_and_ends_cleanly_on_sigint(ros_env):
    proc = subprocess.Popen(
        [sys.executable, '-c', RUN_NODE_CHILD],
        env=ros_env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    time.sleep(3.0)
    proc.send_signal(signal.SIGINT)
    out, _ = proc.communicate(timeout=20)
    lines = out.splitlines()
    assert 'some_node: error: rate = -1 Hz is out of range: allowed (0, 1000]' in lines, out
    assert 'exit 2 ok' in lines, out  # refused, and rclpy shut down again
    assert lines[-1] == 'exit 0' and 'Traceback' not in out, out
