"""`jimi launch` with real ROS processes (heartbeat / relay test nodes), each test in its own
DDS domain: topics appear, a required node killed -> clean shutdown and exit 1, a respawnable
node comes back, Ctrl-C stops everything in reverse order, composed nodes share one process.
"""

from collections.abc import Callable, Iterator
import os
from pathlib import Path
import re
import signal
import subprocess
import sys
import textwrap
import threading
import time

import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from std_msgs.msg import String

pytestmark = pytest.mark.e2e
TIMEOUT = 60.0  # s: generous, the machine is shared


class Launch:
    """``jimi launch FILE ARGS`` as a child process, its merged output collected by a thread."""

    def __init__(self, env: dict[str, str], *argv: str) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, '-m', 'jimi_bringup.cli.main', 'launch', *argv, '--color', 'never'],
            env=env,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        self.lines: list[str] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.append(line.rstrip('\n'))

    def text(self) -> str:
        return '\n'.join(self.lines)

    def wait_for(self, pattern: str, count: int = 1, timeout: float = TIMEOUT) -> list[str]:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            found = re.findall(pattern, self.text())
            if len(found) >= count:
                return found
            if self.proc.poll() is not None and not self._reader.is_alive():
                break
            time.sleep(0.05)
        raise AssertionError(f'{pattern!r} x{count} not seen; output:\n{self.text()}')

    def pid_of(self, label: str, restart: int = 0) -> int:
        found = self.wait_for(rf"started '{re.escape(label)}' \(pid (\d+)[,)]", count=restart + 1)
        return int(found[restart])

    def finish(self, timeout: float = TIMEOUT) -> int:
        try:
            code = self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            raise AssertionError(f'launcher still running; output:\n{self.text()}') from None
        self._reader.join(timeout=5.0)
        return code

    def kill_all(self) -> None:
        """Last-resort cleanup: the launcher and every pid it reported."""
        for pid in {int(p) for p in re.findall(r'\(pid (\d+)', self.text())}:
            try:
                os.killpg(pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()


class Watcher:
    """Subscribes to std_msgs/String topics in a private rclpy context (the test's domain)."""

    def __init__(self, topics: list[str]) -> None:
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('launch_test_watcher', context=self.context)
        self.messages: dict[str, list[str]] = {t: [] for t in topics}
        self._lock = threading.Lock()
        for topic in topics:
            self.node.create_subscription(String, topic, self._callback(topic), 10)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.thread.start()

    def _callback(self, topic: str) -> Callable[[String], None]:
        def store(msg: String) -> None:
            with self._lock:
                self.messages[topic].append(msg.data)

        return store

    def wait(
        self,
        topic: str,
        predicate: Callable[[str], bool] = lambda _: True,
        timeout: float = TIMEOUT,
    ) -> str:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self._lock:
                for data in self.messages[topic]:
                    if predicate(data):
                        return data
            time.sleep(0.05)
        raise AssertionError(f'no matching message on {topic} within {timeout} s')

    def clear(self) -> None:
        with self._lock:
            for msgs in self.messages.values():
                msgs.clear()

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
        self.thread.join(timeout=5.0)


@pytest.fixture
def launches(ros_env: dict[str, str]) -> Iterator[list[Launch]]:
    started: list[Launch] = []
    yield started
    for launch in started:
        launch.kill_all()


def gone(pid: int, timeout: float = 10.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return True
        time.sleep(0.05)
    return False


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / 'test.launch.yaml'
    path.write_text(textwrap.dedent(text))
    return path


THREE = """
launch:
  - node: {pkg: jimi_bringup, exec: heartbeat, name: one, namespace: a,
           param: [{name: period, value: 0.1}]}
  - node: {pkg: jimi_bringup, exec: heartbeat, name: two, namespace: b,
           param: [{name: period, value: 0.1}]}
  - node: {pkg: jimi_bringup, exec: relay, remap: [{from: input, to: /a/heartbeat}]}
"""


def test_every_node_starts_topics_appear_and_ctrl_c_stops_in_reverse_order(
    ros_env: dict[str, str], launches: list[Launch], tmp_path: Path
) -> None:
    watcher = Watcher(['/a/heartbeat', '/b/heartbeat', '/output'])
    try:
        launch = Launch(ros_env, str(write(tmp_path, THREE)))
        launches.append(launch)
        pids = {label: launch.pid_of(label) for label in ('a/one', 'b/two', 'relay')}
        assert watcher.wait('/a/heartbeat').startswith('/a/one ')
        assert watcher.wait('/b/heartbeat').startswith('/b/two ')
        relayed = watcher.wait('/output')
        assert relayed.startswith('/relay ') and ' /a/one ' in relayed
        launch.proc.send_signal(signal.SIGINT)  # what a terminal's Ctrl-C delivers
        assert launch.finish() == 0
    finally:
        watcher.close()
    exits = re.findall(r"process '([\w/]+)' \(pid \d+\) exited with code (\d+)", launch.text())
    assert exits == [('relay', '0'), ('b/two', '0'), ('a/one', '0')]
    assert 'shutting down (SIGINT received) in reverse start order' in launch.text()
    assert all(gone(pid) for pid in pids.values())
    # ros_env points ROS_LOG_DIR into tmp_path: the launcher's own log is kept there too.
    (launch_log,) = (tmp_path / 'ros_log' / 'jimi_launch').glob('*-test-*/launch.log')
    assert "started 'relay'" in launch_log.read_text()


REQUIRED = """
launch:
  - node: {pkg: jimi_bringup, exec: heartbeat, name: bystander}
  - node: {pkg: jimi_bringup, exec: heartbeat, name: vital, on_exit: shutdown}
"""


def test_required_node_killed_reports_shuts_down_and_exits_nonzero(
    ros_env: dict[str, str], launches: list[Launch], tmp_path: Path
) -> None:
    launch = Launch(ros_env, str(write(tmp_path, REQUIRED)))
    launches.append(launch)
    bystander = launch.pid_of('bystander')
    vital = launch.pid_of('vital')
    watcher = Watcher(['/heartbeat'])
    try:
        watcher.wait('/heartbeat', lambda d: d.startswith('/vital '))
        watcher.wait('/heartbeat', lambda d: d.startswith('/bystander '))  # up, handlers set
    finally:
        watcher.close()
    os.kill(vital, signal.SIGKILL)
    assert launch.finish() == 1
    text = launch.text()
    assert "required process 'vital' died (signal SIGKILL)" in text
    assert re.search(r"process 'bystander' \(pid \d+\) exited with code 0", text)  # clean
    assert gone(bystander)


RESPAWN = """
launch:
  - node: {pkg: jimi_bringup, exec: heartbeat, name: phoenix, respawn: 'true',
           respawn_delay: 0.5, param: [{name: period, value: 0.1}]}
"""


def test_respawnable_node_killed_comes_back(
    ros_env: dict[str, str], launches: list[Launch], tmp_path: Path
) -> None:
    watcher = Watcher(['/heartbeat'])
    try:
        launch = Launch(ros_env, str(write(tmp_path, RESPAWN)))
        launches.append(launch)
        first = launch.pid_of('phoenix')
        watcher.wait('/heartbeat', lambda d: d.split()[2] == str(first))
        os.kill(first, signal.SIGKILL)
        second = launch.pid_of('phoenix', restart=1)
        assert second != first
        # The new process publishes again (its pid is in the message text).
        watcher.wait('/heartbeat', lambda d: d.split()[2] == str(second))
        launch.wait_for(r"respawning 'phoenix' in 0\.5 s")
        launch.proc.send_signal(signal.SIGTERM)
        assert launch.finish() == 0
    finally:
        watcher.close()
    assert gone(second)


COMPOSED = """
launch:
  - arg: {name: compose, default: 'true', choice: [{value: 'true'}, {value: 'false'}]}
  - let: {name: jimi_container, value: "$(if $(var compose) box)"}
  - node: {pkg: jimi_bringup, exec: heartbeat, name: beat, param: [{name: period, value: 0.1}]}
  - node: {pkg: jimi_bringup, exec: relay, name: echo, remap: [{from: input, to: heartbeat}]}
"""


@pytest.mark.parametrize('compose', ['true', 'false'])
def test_composed_nodes_share_one_process_and_exchange_messages(
    ros_env: dict[str, str], launches: list[Launch], tmp_path: Path, compose: str
) -> None:
    watcher = Watcher(['/output'])
    try:
        launch = Launch(ros_env, str(write(tmp_path, COMPOSED)), f'compose:={compose}')
        launches.append(launch)
        # '/echo <relay pid> /beat <count> <heartbeat pid> <send time>'
        relayed = watcher.wait('/output').split()
        assert relayed[0] == '/echo' and relayed[2] == '/beat'
        relay_pid, beat_pid = int(relayed[1]), int(relayed[4])
        if compose == 'true':
            box = launch.pid_of('box')
            assert relay_pid == beat_pid == box
            assert "started 'beat'" not in launch.text()
        else:
            assert relay_pid == launch.pid_of('echo') and beat_pid == launch.pid_of('beat')
            assert relay_pid != beat_pid
        launch.proc.send_signal(signal.SIGINT)
        assert launch.finish() == 0
    finally:
        watcher.close()
    assert gone(relay_pid) and gone(beat_pid)


def test_bad_argument_starts_nothing(ros_env: dict[str, str], tmp_path: Path) -> None:
    path = write(
        tmp_path,
        """
        launch:
          - arg: {name: source, default: sim, choice: [{value: sim_udp}, {value: sim},
                  {value: hardware}]}
          - node: {pkg: jimi_bringup, exec: heartbeat}
        """,
    )
    result = subprocess.run(
        [sys.executable, '-m', 'jimi_bringup.cli.main', 'launch', str(path), 'source:=typo'],
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
    )
    assert result.returncode == 2
    assert 'choices: sim_udp | sim | hardware' in result.stderr
    assert 'started' not in result.stdout + result.stderr


BROKEN_PLUGIN = """
launch:
  - node: {pkg: jimi_bringup, exec: heartbeat, name: bystander}
  - let: {name: jimi_container, value: box}
  - node: {pkg: jimi_bringup, exec: relay, on_exit: shutdown}
  - node: {pkg: jimi_bringup, exec: heartbeat, name: bad, param: [{name: period, value: -1.0}]}
"""


def test_container_whose_plugin_fails_is_reported_and_stops_the_launch(
    ros_env: dict[str, str], launches: list[Launch], tmp_path: Path
) -> None:
    launch = Launch(ros_env, str(write(tmp_path, BROKEN_PLUGIN)))
    launches.append(launch)
    assert launch.finish() == 1
    text = launch.text()
    assert 'period' in text  # the node's own error, printed by the container
    assert re.search(r"required process 'box' died \(code 1\)", text)
    # The bystander may still be starting (importing) when the shutdown comes: a clean stop is
    # its exit on the SIGINT, by its handler (code 0) or before rclpy installed one (SIGINT).
    assert re.search(r"process 'bystander' \(pid \d+\) exited with (code 0|signal SIGINT)", text)


def test_sighup_closing_the_terminal_also_stops_everything_cleanly(
    ros_env: dict[str, str], launches: list[Launch], tmp_path: Path
) -> None:
    path = write(tmp_path, 'launch:\n  - node: {pkg: jimi_bringup, exec: heartbeat}\n')
    launch = Launch(ros_env, str(path))
    launches.append(launch)
    pid = launch.pid_of('heartbeat')
    watcher = Watcher(['/heartbeat'])
    try:
        watcher.wait('/heartbeat')  # up, with its SIGINT handler installed
    finally:
        watcher.close()
    launch.proc.send_signal(signal.SIGHUP)
    assert launch.finish() == 0
    assert 'shutting down (SIGHUP received)' in launch.text()
    assert re.search(r"process 'heartbeat' \(pid \d+\) exited with code 0", launch.text())
    assert gone(pid)
