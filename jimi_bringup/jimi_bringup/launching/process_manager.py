"""The process manager: one OS process per ProcessSpec, output prefixing, respawn, shutdown.

Behaviour (the contract the tests pin):

- Processes start in plan order, each in its own process group (so a terminal Ctrl-C reaches
  only the launcher, which then stops the nodes in order), stdin closed, stdout and stderr merged
  and printed line by line as ``[label] line``, coloured per process when the output is a TTY.
- A process that exits: respawned after ``respawn_delay`` s when respawnable (up to
  ``respawn_max_retries``); else, when required, the launcher reports it, shuts everything down
  and exits 1; else it is reported and the rest keeps running.
- SIGINT / SIGTERM / SIGHUP (terminal closed) to the launcher (or ``request_shutdown``):
  ordered shutdown in reverse start order; each process gets SIGINT, then SIGTERM after
  ``sigint_timeout`` s, then SIGKILL after as long again. A second signal cuts each wait to
  0.5 s. The exit code is 0 for a requested shutdown,
  1 when a required process died or (when everything ended by itself) any process failed.
"""

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
import os
from pathlib import Path
import signal
import subprocess
import sys
import threading
import time
from typing import IO, Any, TextIO

from jimi_bringup.launching.resolve import ProcessSpec

_COLOURS = ('36', '32', '33', '35', '34', '96', '92', '93', '95', '94', '91')
_RESET = '\033[0m'
LAUNCH_LABEL = 'launch'
ESCALATED_GRACE = 0.5  # s a process still gets per signal after a second Ctrl-C
KILL_WAIT = 5.0  # s to wait for a SIGKILLed process to be reaped


@dataclass
class _Managed:
    spec: ProcessSpec
    index: int
    colour: str
    popen: subprocess.Popen[bytes] | None = None
    reader: threading.Thread | None = None
    state: str = 'pending'  # pending | running | respawn_wait | exited
    next_start: float = 0.0  # s (monotonic) of the next respawn
    starts: int = 0
    returncode: int | None = None


def describe_returncode(code: int) -> str:
    """``code 3`` or ``signal SIGKILL`` for a Popen return code."""
    if code < 0:
        try:
            return f'signal {signal.Signals(-code).name}'
        except ValueError:
            return f'signal {-code}'
    return f'code {code}'


class ProcessManager:
    """Runs a list of ProcessSpecs until they end, a required one dies, or shutdown is asked."""

    def __init__(
        self,
        processes: Sequence[ProcessSpec],
        *,
        stream: TextIO | None = None,
        log_stream: TextIO | None = None,
        colour: bool | None = None,
        base_env: Mapping[str, str] | None = None,
        poll_period: float = 0.05,
        clock: Callable[[], float] = time.monotonic,
        log_dir: Path | None = None,
    ) -> None:
        """``stream``: node output (stdout); ``log_stream``: launcher messages (stderr).

        ``colour``: None = when ``stream`` is a TTY and NO_COLOR is unset. ``poll_period``:
        s between checks of the children. ``log_dir``: also write each process's output to
        ``<log_dir>/<label>.log`` and the launcher's messages to ``launch.log`` (no colour).
        """
        self.stream = stream if stream is not None else sys.stdout
        self.log_stream = log_stream if log_stream is not None else sys.stderr
        env = dict(os.environ if base_env is None else base_env)
        if colour is None:
            colour = bool(getattr(self.stream, 'isatty', lambda: False)()) and (
                'NO_COLOR' not in env
            )
        self.colour = colour
        env.setdefault('PYTHONUNBUFFERED', '1')
        env.setdefault('RCUTILS_COLORIZED_OUTPUT', '1' if colour else '0')
        self.base_env = env
        self.poll_period = poll_period
        self.clock = clock
        self.log_dir = log_dir
        self._files: dict[str, IO[str]] = {}
        self._files_closed = False
        if log_dir is not None:
            log_dir.mkdir(parents=True, exist_ok=True)
        self._managed = [
            _Managed(spec=s, index=i, colour=_COLOURS[i % len(_COLOURS)])
            for i, s in enumerate(processes)
        ]
        self._lock = threading.Lock()  # output lines; never taken in a signal handler
        self._shutdown_reason: str | None = None
        self._escalate = False
        self._exit_code = 0
        self._output_broken = False  # node output can no longer be written: drain, drop

    # -- output ---------------------------------------------------------------------------
    def _prefix(self, label: str, colour: str, stream: TextIO) -> str:
        use = self.colour if stream is self.stream else self.colour and stream.isatty()
        if use:
            return f'\033[{colour}m[{label}]{_RESET} '
        return f'[{label}] '

    def _to_file(self, label: str, line: str) -> None:
        """Append ``line`` to ``<log_dir>/<label>.log`` (caller holds the lock)."""
        if self.log_dir is None or self._files_closed:
            return
        try:
            if label not in self._files:
                name = label.replace('/', '__') + '.log'
                self._files[label] = (self.log_dir / name).open('a', encoding='utf-8')
            self._files[label].write(line + '\n')
            self._files[label].flush()
        except OSError as exc:  # disk full, folder gone: say so once, keep the terminal output
            self._files_closed = True
            try:
                self.log_stream.write(f'[{LAUNCH_LABEL}] log files stopped: {exc}\n')
            except (BrokenPipeError, ValueError):
                pass

    def log(self, message: str) -> None:
        """A launcher message, ``[launch] message`` (dropped once the stream is gone)."""
        prefix = self._prefix(LAUNCH_LABEL, '1', self.log_stream)
        with self._lock:
            self._to_file(LAUNCH_LABEL, message)
            try:
                self.log_stream.write(f'{prefix}{message}\n')
                self.log_stream.flush()
            except (BrokenPipeError, ValueError):
                pass  # nobody reads the launcher's messages any more; keep managing

    def _pump(self, m: _Managed, pipe: IO[bytes]) -> None:
        prefix = self._prefix(m.spec.label, m.colour, self.stream)
        for raw in iter(pipe.readline, b''):  # drained even when the output is gone:
            # a full pipe would block the node
            line = raw.decode('utf-8', errors='replace').rstrip('\r\n')
            with self._lock:
                self._to_file(m.spec.label, line)
                if self._output_broken:
                    continue
                try:
                    self.stream.write(f'{prefix}{line}\n')
                    self.stream.flush()
                except (BrokenPipeError, ValueError):  # reader gone (| head), stream closed
                    self._output_broken = True
        pipe.close()

    # -- lifecycle ------------------------------------------------------------------------
    def pids(self) -> dict[str, int]:
        """Current PID of every running process, by label."""
        return {
            m.spec.label: m.popen.pid
            for m in self._managed
            if m.popen is not None and m.state == 'running'
        }

    def request_shutdown(self, reason: str) -> None:
        """Ask for an ordered shutdown (from any thread); asked again: escalate.

        Only plain attribute stores: it runs inside signal handlers too, where taking a lock
        (an Event.set, a log line) can deadlock with the interrupted main thread holding it.
        The main loop polls these flags every ``poll_period`` s.
        """
        if self._shutdown_reason is not None:
            self._escalate = True
        else:
            self._shutdown_reason = reason

    def _on_signal(self, signum: int, _frame: object) -> None:
        self.request_shutdown(f'{signal.Signals(signum).name} received')

    def _start(self, m: _Managed) -> None:
        env = dict(self.base_env)
        env.update(dict(m.spec.env))
        try:
            popen = subprocess.Popen(
                list(m.spec.cmd),
                stdin=subprocess.DEVNULL,
                stdout=subprocess.PIPE,
                stderr=subprocess.STDOUT,
                env=env,
                process_group=0,
            )
        except OSError as exc:
            m.state = 'exited'
            m.returncode = 127
            self.log(f'cannot start {m.spec.label!r} ({m.spec.cmd[0]}): {exc.strerror}')
            self._after_exit(m, 127)
            return
        m.popen = popen
        m.starts += 1
        m.state = 'running'
        m.returncode = None
        assert popen.stdout is not None
        m.reader = threading.Thread(
            target=self._pump, args=(m, popen.stdout), name=f'out-{m.spec.label}', daemon=True
        )
        m.reader.start()
        again = f', restart {m.starts - 1}' if m.starts > 1 else ''
        self.log(f'started {m.spec.label!r} (pid {popen.pid}{again})')

    def _after_exit(self, m: _Managed, code: int) -> None:
        spec = m.spec
        retries_left = spec.respawn_max_retries < 0 or m.starts <= spec.respawn_max_retries
        if self._shutdown_reason is not None:
            m.state = 'exited'
        elif spec.respawn and retries_left:
            m.state = 'respawn_wait'
            m.next_start = self.clock() + spec.respawn_delay
            self.log(f'respawning {spec.label!r} in {spec.respawn_delay:g} s')
        elif spec.required:
            m.state = 'exited'
            self._exit_code = 1
            self.log(f'required process {spec.label!r} died ({describe_returncode(code)})')
            self.request_shutdown(f'required process {spec.label!r} died')
        else:
            m.state = 'exited'
            if code != 0:
                self._exit_code = 1

    def _reap(self, m: _Managed) -> None:
        assert m.popen is not None
        code = m.popen.returncode
        m.returncode = code
        self.log(
            f'process {m.spec.label!r} (pid {m.popen.pid}) exited with {describe_returncode(code)}'
        )
        if m.reader is not None:
            m.reader.join(timeout=1.0)
        self._after_exit(m, code)

    def _wait(self, m: _Managed, timeout: float) -> bool:
        """Wait up to ``timeout`` s for ``m`` to exit; an escalation cuts it to 0.5 s."""
        assert m.popen is not None
        deadline = self.clock() + timeout
        while self.clock() < deadline:
            if m.popen.poll() is not None:
                return True
            if self._escalate:
                deadline = min(deadline, self.clock() + ESCALATED_GRACE)
            time.sleep(min(self.poll_period, 0.02))
        return m.popen.poll() is not None

    def _signal(self, m: _Managed, sig: signal.Signals) -> None:
        assert m.popen is not None
        try:
            os.killpg(m.popen.pid, sig)
        except ProcessLookupError:
            pass  # already gone: poll() reaps it below

    def _stop(self, m: _Managed) -> None:
        """SIGINT, then SIGTERM, then SIGKILL, each after ``sigint_timeout`` s."""
        assert m.popen is not None
        for step, sig in enumerate((signal.SIGINT, signal.SIGTERM)):
            if m.popen.poll() is not None:
                break
            if step > 0:
                self.log(f'{m.spec.label!r} still running after SIGINT: sending {sig.name}')
            self._signal(m, sig)
            if self._wait(m, m.spec.sigint_timeout):
                break
        if m.popen.poll() is None:
            self.log(f'{m.spec.label!r} still running after SIGTERM: sending SIGKILL')
            self._signal(m, signal.SIGKILL)
            try:
                m.popen.wait(timeout=KILL_WAIT)
            except subprocess.TimeoutExpired:
                # Unkillable (uninterruptible sleep): say so, and leave it rather than hang.
                self.log(f'{m.spec.label!r} (pid {m.popen.pid}) survived SIGKILL: abandoned')
                m.state = 'exited'
                self._exit_code = 1
                return
        self._reap(m)

    def _shutdown(self) -> None:
        self.log(f'shutting down ({self._shutdown_reason}) in reverse start order')
        for m in reversed(self._managed):
            if m.state == 'running':
                self._stop(m)
            elif m.state in ('respawn_wait', 'pending'):
                m.state = 'exited'

    def run(self) -> int:
        """Start everything, supervise, shut down; returns the launcher's exit code."""
        handlers: dict[signal.Signals, Any] = {}
        if threading.current_thread() is threading.main_thread():
            for signum in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
                handlers[signum] = signal.signal(signum, self._on_signal)
        try:
            if self.log_dir is not None:
                self.log(f'output also written to {self.log_dir}/<name>.log')
            for m in self._managed:
                if self._shutdown_reason is not None:
                    break
                self._start(m)
            while self._shutdown_reason is None:
                now = self.clock()
                for m in self._managed:
                    if m.state == 'running' and m.popen is not None and m.popen.poll() is not None:
                        self._reap(m)
                    elif m.state == 'respawn_wait' and now >= m.next_start:
                        self._start(m)
                if self._shutdown_reason is None and all(
                    m.state == 'exited' for m in self._managed
                ):
                    self.log(f'every process has ended, exit code {self._exit_code}')
                    return self._exit_code
                time.sleep(self.poll_period)
            self._shutdown()
            self.log(f'done, exit code {self._exit_code}')
            return self._exit_code
        finally:
            if any(m.state == 'running' for m in self._managed):
                # Only reached on an exception inside the loop: never leave orphans.
                self._escalate = True
                for m in self._managed:
                    if m.state == 'running' and m.popen is not None:
                        self._signal(m, signal.SIGKILL)
                        m.popen.wait(timeout=5.0)
            for signum, handler in handlers.items():
                signal.signal(signum, handler)
            with self._lock:
                self._files_closed = True
                for f in self._files.values():
                    f.close()
