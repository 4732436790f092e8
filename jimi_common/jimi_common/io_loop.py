"""One I/O thread for every socket of a composed process (ros2_control's single loop).

A node alone runs its socket on a thread of its own (the driver's board I/O, the Vicon
reader). Composed, those threads fought for the GIL: each sendto or recv released it, the
other reader took it and the first waited up to the switch interval to get it back, and the
intra-process chain they both feed (the state estimator) held locks the other waited on. On the
robot's two cores that contention cost more than the work. A container therefore installs one
`IoLoop` (see `install`): nodes register their sockets with a handler (`add_reader`) and their
periodic duties (`add_periodic`), and one thread waits on all of them with select() and runs
each handler to completion, so the 1 kHz chain never waits for another thread.

Work that may wait (the intra-process bus's CONTROL and MONITOR lanes: estimators,
controllers) is the loop's background (`set_background`): one unit of it runs between two
passes over the sockets, so a socket's handler waits at most one background callback.

A handler that raises is removed and its `on_error` called with the exception (the driver makes
its boards safe and reports it); the loop goes on serving the others.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
import functools
import os
import select
import socket
import threading
import time
from typing import Any
import weakref

MAX_WAIT = 0.02  # longest select() wait: registrations are seen within it [s]
_LOOPS: weakref.WeakKeyDictionary[Any, IoLoop] = weakref.WeakKeyDictionary()


@dataclass
class _Reader:
    sock: Any
    handler: Callable[[], None]
    on_error: Callable[[BaseException], None] | None


@dataclass
class Periodic:
    """A duty run every `period` [s] on the loop's thread."""

    period: float
    fn: Callable[[float], None]  # called with time.monotonic() [s]
    due: float = 0.0


class IoLoop:
    """select() over the registered sockets, handlers and periodic duties on one thread."""

    def __init__(self, name: str = 'io-loop') -> None:
        """A stopped loop; `start()` runs it."""
        self.name = name
        self._readers: dict[int, _Reader] = {}
        self._periodic: list[Periodic] = []
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._priority = 0
        self.policy = 'normal'  # the thread's scheduling, as applied
        self.errors: list[str] = []
        self._background: Callable[[], bool] | None = None
        self._background_due = False
        self._wake_rx, self._wake_tx = socket.socketpair()  # wakes select() from other threads
        self._wake_rx.setblocking(False)
        self._wake_tx.setblocking(False)

    def set_background(self, run_one: Callable[[], bool]) -> None:
        """Run `run_one()` between socket passes while work waits (see `wake`).

        `run_one` returns whether more waits (intra_process.IntraProcessBus.run_pending).
        """
        self._background = run_one

    def wake(self) -> None:
        """Background work is waiting (any thread)."""
        self._background_due = True
        if threading.current_thread() is not self._thread:
            self.start()
            try:
                self._wake_tx.send(b'\0')
            except (BlockingIOError, OSError):  # a wake-up is already pending
                pass

    def add_reader(
        self,
        sock: Any,
        handler: Callable[[], None],
        on_error: Callable[[BaseException], None] | None = None,
    ) -> None:
        """Call `handler()` (on the loop's thread) whenever `sock` is readable."""
        with self._lock:
            self._readers[sock.fileno()] = _Reader(sock, handler, on_error)
        self.start()

    def remove_reader(self, sock: Any) -> None:
        """Stop serving `sock` (before closing it)."""
        with self._lock:
            for fd, reader in list(self._readers.items()):
                if reader.sock is sock:
                    del self._readers[fd]

    def add_periodic(self, period: float, fn: Callable[[float], None]) -> Periodic:
        """Call `fn(time.monotonic())` about every `period` [s] on the loop's thread."""
        if not period > 0.0:
            raise ValueError(f'period = {period} s must be > 0')
        duty = Periodic(period, fn, time.monotonic() + period)
        with self._lock:
            self._periodic.append(duty)
        self.start()
        return duty

    def remove_periodic(self, duty: Periodic) -> None:
        """Stop a periodic duty."""
        with self._lock:
            if duty in self._periodic:
                self._periodic.remove(duty)

    def request_priority(self, priority: int) -> None:
        """Run the thread SCHED_FIFO at `priority` (the highest any user asked for)."""
        self._priority = max(self._priority, priority)

    def start(self) -> None:
        """Start the thread (once)."""
        with self._lock:
            if self._thread is not None:
                return
            self._thread = threading.Thread(target=self._run, name=self.name, daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """End the thread (handlers in progress finish)."""
        self._stop.set()
        try:
            self._wake_tx.send(b'\0')
        except (BlockingIOError, OSError):
            pass
        thread = self._thread
        if thread is not None and thread is not threading.current_thread():
            thread.join(timeout=2.0)
        self._wake_rx.close()  # a later wake() finds it closed: OSError, ignored
        self._wake_tx.close()

    def _run(self) -> None:
        applied = 0
        while not self._stop.is_set():
            if self._priority > applied:
                applied = self._priority
                try:  # this thread only: the 1 kHz chain must not wait behind the host
                    os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(applied))
                    self.policy = f'SCHED_FIFO {applied}'
                except (PermissionError, OSError) as exc:
                    self.policy = f'normal (SCHED_FIFO {applied} refused: {exc.strerror})'
            with self._lock:
                readers = dict(self._readers)
                periodic = list(self._periodic)
            now = time.monotonic()
            wait = 0.0 if self._background_due else MAX_WAIT
            for duty in periodic:
                wait = min(wait, max(duty.due - now, 0.0))
            wake_fd = self._wake_rx.fileno()
            try:
                ready, _, _ = select.select([*readers, wake_fd], [], [], wait)
            except (OSError, ValueError):  # a socket closed under us: next round
                ready = []
            for fd in ready:
                if fd == wake_fd:
                    self._drain_wake()
                else:
                    reader = readers[fd]
                    self._call(reader.handler, reader)
            now = time.monotonic()
            for duty in periodic:
                if now >= duty.due:
                    duty.due = max(duty.due + duty.period, now)
                    self._call(functools.partial(duty.fn, now), None)
            if self._background_due and self._background is not None:
                self._background_due = False  # before the run: a wake() during it stands
                more = False
                try:
                    more = self._background()
                except Exception as exc:  # noqa: BLE001 (reported, the loop goes on)
                    self.errors.append(f'{type(exc).__name__}: {exc}')
                self._background_due = self._background_due or more

    def _drain_wake(self) -> None:
        try:
            while self._wake_rx.recv(64):
                pass
        except (BlockingIOError, OSError):
            pass

    def _call(self, fn: Callable[[], None], reader: _Reader | None) -> None:
        try:
            fn()
        except Exception as exc:  # noqa: BLE001 (reported to its owner, the loop goes on)
            self.errors.append(f'{type(exc).__name__}: {exc}')
            if reader is not None:
                self.remove_reader(reader.sock)
                if reader.on_error is not None:
                    reader.on_error(exc)


def install(context: Any) -> IoLoop:
    """Give a context (a composition container's) its I/O loop."""
    loop = _LOOPS.get(context)
    if loop is None:
        loop = _LOOPS[context] = IoLoop()
    return loop


def loop_for(context: Any) -> IoLoop | None:
    """The I/O loop of a context, or None (a node running alone)."""
    return _LOOPS.get(context)
