"""The process manager with plain (non-ROS) processes: output, respawn, required, shutdown."""

import io
import os
from pathlib import Path
import re
import sys
import threading
import time

import pytest

from jimi_bringup.launching.process_manager import ProcessManager, describe_returncode
from jimi_bringup.launching.resolve import ProcessSpec

PY = sys.executable


def spec(
    label: str,
    code: str,
    *,
    respawn: bool = False,
    delay: float = 0.1,
    retries: int = -1,
    required: bool = False,
    sigint_timeout: float = 5.0,
    env: tuple[tuple[str, str], ...] = (),
) -> ProcessSpec:
    return ProcessSpec(
        label=label,
        kind='node',
        cmd=(PY, '-c', code),
        env=env,
        respawn=respawn,
        respawn_delay=delay,
        respawn_max_retries=retries,
        required=required,
        sigint_timeout=sigint_timeout,
        nodes=(),
    )


# A process that prints a ready line then waits for SIGINT (KeyboardInterrupt) and exits 0.
WAIT = (
    'import sys, time\n'
    "print('ready', flush=True)\n"
    'try:\n'
    '    time.sleep(120)\n'
    'except KeyboardInterrupt:\n'
    "    print('bye', flush=True)\n"
)
IGNORE_SIGINT = (
    'import signal, time\n'
    'signal.signal(signal.SIGINT, signal.SIG_IGN)\n'
    "print('ready', flush=True)\n"
    'time.sleep(120)\n'
)


class Run:
    """ProcessManager.run() in a background thread, with captured output."""

    def __init__(self, specs: list[ProcessSpec], colour: bool = False) -> None:
        self.out = io.StringIO()
        self.manager = ProcessManager(
            specs, stream=self.out, log_stream=self.out, colour=colour, poll_period=0.02
        )
        self.code: int | None = None
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self) -> None:
        self.code = self.manager.run()

    def text(self) -> str:
        return self.out.getvalue()

    def wait_for(self, pattern: str, timeout: float = 30.0, count: int = 1) -> list[str]:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            found = re.findall(pattern, self.text())
            if len(found) >= count:
                return found
            time.sleep(0.02)
        raise AssertionError(f'{pattern!r} x{count} not seen in:\n{self.text()}')

    def join(self, timeout: float = 60.0) -> int:
        self.thread.join(timeout)
        assert not self.thread.is_alive(), self.text()
        assert self.code is not None
        return self.code


def gone(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    return False


def test_output_is_prefixed_per_process_and_uncoloured_when_not_a_tty() -> None:
    run = Run([spec('alpha', "print('one'); print('two')"), spec('beta', "print('three')")])
    assert run.join() == 0
    text = run.text()
    assert '[alpha] one\n' in text and '[alpha] two\n' in text and '[beta] three\n' in text
    assert '\033[' not in text
    assert '[launch] every process has ended' in text


def test_colour_prefixes_differ_per_process() -> None:
    run = Run([spec('a', "print('x')"), spec('b', "print('y')")], colour=True)
    assert run.join() == 0
    colours = dict(re.findall(r'\033\[(\d+)m\[(a|b)\]', run.text()))
    assert set(colours.values()) == {'a', 'b'} and len(colours) == 2


def test_env_of_the_spec_reaches_the_process() -> None:
    run = Run([spec('e', "import os; print(os.environ['JIMI_X'])", env=(('JIMI_X', '42'),))])
    assert run.join() == 0
    assert '[e] 42' in run.text()


def test_a_failing_non_required_process_does_not_stop_the_others_but_sets_exit_1() -> None:
    run = Run([spec('bad', 'raise SystemExit(4)'), spec('good', 'import time; time.sleep(0.5)')])
    assert run.join() == 1
    text = run.text()
    assert "process 'bad'" in text and 'exited with code 4' in text
    assert re.search(r"process 'good' \(pid \d+\) exited with code 0", text)


def test_required_process_death_shuts_the_rest_down_and_exits_1() -> None:
    run = Run([spec('waiter', WAIT), spec('crit', 'import time; time.sleep(0.3)', required=True)])
    run.wait_for(r'\[waiter\] ready')
    assert run.join() == 1
    text = run.text()
    assert "required process 'crit' died (code 0)" in text
    assert "shutting down (required process 'crit' died)" in text
    assert '[waiter] bye' in text  # stopped by SIGINT, cleanly
    assert re.search(r"process 'waiter' \(pid \d+\) exited with code 0", text)


def test_respawn_with_max_retries_then_give_up() -> None:
    run = Run([spec('flaky', "print('up'); raise SystemExit(2)", respawn=True, retries=2)])
    assert run.join() == 1
    text = run.text()
    assert len(re.findall(r"started 'flaky'", text)) == 3  # first start + 2 retries
    assert 'restart 2)' in text
    assert text.count("respawning 'flaky' in 0.1 s") == 2


def test_required_and_respawnable_is_required_once_retries_are_spent() -> None:
    run = Run(
        [
            spec('waiter', WAIT),
            spec('r', 'raise SystemExit(5)', respawn=True, retries=1, required=True),
        ]
    )
    assert run.join() == 1
    assert len(re.findall(r"started 'r'", run.text())) == 2
    assert "required process 'r' died (code 5)" in run.text()


def test_ordered_shutdown_reverse_start_order_and_escalation() -> None:
    run = Run(
        [
            spec('first', WAIT),
            spec('stubborn', IGNORE_SIGINT, sigint_timeout=0.5),
            spec('last', WAIT),
        ]
    )
    run.wait_for(r'\] ready', count=3)
    pids = run.manager.pids()
    assert set(pids) == {'first', 'stubborn', 'last'}
    run.manager.request_shutdown('test')
    assert run.join() == 0
    text = run.text()
    exits = re.findall(r"process '(\w+)' \(pid \d+\) exited with (code \d+|signal \w+)", text)
    assert [label for label, _ in exits] == ['last', 'stubborn', 'first']
    assert dict(exits) == {'last': 'code 0', 'stubborn': 'signal SIGTERM', 'first': 'code 0'}
    assert "'stubborn' still running after SIGINT: sending SIGTERM" in text
    assert all(gone(pid) for pid in pids.values())


def test_sigkill_when_sigterm_is_ignored_too() -> None:
    code = (
        'import signal, time\n'
        'signal.signal(signal.SIGINT, signal.SIG_IGN)\n'
        'signal.signal(signal.SIGTERM, signal.SIG_IGN)\n'
        "print('ready', flush=True)\n"
        'time.sleep(120)\n'
    )
    run = Run([spec('deaf', code, sigint_timeout=0.3)])
    run.wait_for(r'\[deaf\] ready')
    run.manager.request_shutdown('test')
    assert run.join() == 0
    assert 'exited with signal SIGKILL' in run.text()


def test_unstartable_executable_is_reported() -> None:
    bad = ProcessSpec(
        label='ghost',
        kind='node',
        cmd=('/nonexistent/ghost',),
        env=(),
        respawn=False,
        respawn_delay=0.0,
        respawn_max_retries=-1,
        required=True,
        sigint_timeout=1.0,
        nodes=(),
    )
    run = Run([bad, spec('w', WAIT)])
    assert run.join() == 1
    assert "cannot start 'ghost'" in run.text()
    assert "started 'w'" not in run.text()  # shutdown was requested before it started


@pytest.mark.parametrize(('code', 'text'), [(0, 'code 0'), (3, 'code 3'), (-9, 'signal SIGKILL')])
def test_describe_returncode(code: int, text: str) -> None:
    assert describe_returncode(code) == text


class BrokenAfter(io.StringIO):
    """An output that breaks (like `jimi launch ... | head`) after a few lines."""

    def __init__(self, lines: int) -> None:
        super().__init__()
        self.left = lines

    def write(self, text: str) -> int:
        if self.left <= 0:
            raise BrokenPipeError(32, 'Broken pipe')
        self.left -= 1
        return super().write(text)


def test_a_broken_output_is_drained_so_nodes_never_block() -> None:
    # 200k lines (~2 MB) overflow a 64 kB pipe many times: without draining the child blocks.
    chatty = spec('chatty', "import sys\nfor i in range(200000): print(i)\nprint('end')")
    out = BrokenAfter(5)
    manager = ProcessManager([chatty], stream=out, log_stream=io.StringIO(), poll_period=0.02)
    result: list[int] = []
    thread = threading.Thread(target=lambda: result.append(manager.run()), daemon=True)
    thread.start()
    thread.join(120.0)
    assert not thread.is_alive() and result == [0]
    assert out.getvalue().count('[chatty] ') == 5


def test_plan_helper_validates_like_the_cli(tmp_path: Path) -> None:
    from jimi_bringup.launching import LaunchError, plan

    with pytest.raises(LaunchError, match='no launch file'):
        plan('no_such_description')
    desc = tmp_path / 'x.launch.yaml'
    desc.write_text('launch:\n  - node: {pkg: jimi_bringup, exec: not_installed}\n')
    with pytest.raises(LaunchError, match="'not_installed' of package 'jimi_bringup' not found"):
        plan(str(desc))
    desc.write_text('launch:\n  - node: {pkg: jimi_bringup, exec: heartbeat}\n')
    (proc,) = plan(str(desc)).processes
    assert Path(proc.cmd[0]).name == 'heartbeat'


def test_second_shutdown_request_skips_the_waits() -> None:
    run = Run([spec('stubborn', IGNORE_SIGINT, sigint_timeout=60.0)])
    run.wait_for(r'\[stubborn\] ready')
    start = time.monotonic()
    run.manager.request_shutdown('first Ctrl-C')
    time.sleep(0.5)
    run.manager.request_shutdown('second Ctrl-C')
    assert run.join() == 0
    assert time.monotonic() - start < 30.0  # not the 60 s SIGINT timeout
    assert "'stubborn' still running after SIGINT: sending SIGTERM" in run.text()


def test_log_dir_keeps_every_line_per_process(tmp_path: Path) -> None:
    specs = [spec('ns/alpha', "print('one'); print('two')"), spec('beta', "print('three')")]
    out = io.StringIO()
    manager = ProcessManager(
        specs, stream=out, log_stream=out, colour=True, log_dir=tmp_path / 'logs'
    )
    assert manager.run() == 0
    logs = tmp_path / 'logs'
    assert (logs / 'ns__alpha.log').read_text() == 'one\ntwo\n'  # no prefix, no colour
    assert (logs / 'beta.log').read_text() == 'three\n'
    launch_log = (logs / 'launch.log').read_text()
    assert "started 'ns/alpha'" in launch_log and 'exit code 0' in launch_log
    assert '\033[' in out.getvalue() and '\033[' not in launch_log
