"""The executor every JIMI node spins on, chosen once for the whole suite.

Python overhead, not maths, sets the loop budget (brief): rclpy's default
SingleThreadedExecutor spends ~3x the CPU per callback of rclpy's C++ EventsExecutor
(rclpy.experimental, Jazzy) and doubles the DDS round trip between two processes
(bench/dds_pingpong.py, bench/control_node_rate.py --executor). So nodes spin on the
EventsExecutor by default; the environment variable JIMI_EXECUTOR picks another one for a
whole graph without touching code:

    JIMI_EXECUTOR=events   rclpy.experimental.EventsExecutor (default; sim-time timers work)
    JIMI_EXECUTOR=single   rclpy.executors.SingleThreadedExecutor (rclpy.spin's)

(No MultiThreadedExecutor: its spin() ran a 1 kHz timer 46 times in 3 s here (Jazzy wheels);
only the composition container builds one, when a description asks for threads.)
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
import os
import signal
import threading
from typing import Any

EXECUTORS = ('events', 'single')  # JIMI_EXECUTOR choices
ENV = 'JIMI_EXECUTOR'


def executor_kind(environ: dict[str, str] | None = None) -> str:
    """The executor JIMI_EXECUTOR names ('' or unset: 'events'); refuses unknown names."""
    kind = (os.environ if environ is None else environ).get(ENV, '').strip().lower() or 'events'
    if kind not in EXECUTORS:
        raise ValueError(f'{ENV}={kind!r} is not an executor; allowed: {list(EXECUTORS)}')
    return kind


def make_executor(kind: str | None = None, threads: int = 0, context: Any = None) -> Any:
    """A new executor of `kind` (default: JIMI_EXECUTOR, or 'multi' with `threads`, 0 = 2)."""
    kind = kind or executor_kind()
    if kind == 'events':
        from rclpy.experimental import EventsExecutor

        return EventsExecutor(context=context)
    if kind == 'single':
        from rclpy.executors import SingleThreadedExecutor

        return SingleThreadedExecutor(context=context)
    if kind == 'multi':
        from rclpy.executors import MultiThreadedExecutor

        return MultiThreadedExecutor(num_threads=threads or 2, context=context)
    raise ValueError(f'executor {kind!r} is not known; allowed: {[*EXECUTORS, "multi"]}')


def spin_executor(executor: Any, context: Any, stop: threading.Event | None = None) -> None:
    """spin_once until `stop` is set or the context shuts down (also while inside a wait).

    The one spin loop of the suite: the Jazzy EventsExecutor's spin() starves its own
    callbacks (2 of 2000 timer calls in 2 s, measured) and ignores shutdown.
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException

    try:
        while not (stop is not None and stop.is_set()) and rclpy.ok(context=context):
            executor.spin_once(timeout_sec=0.1)
    except ExternalShutdownException:  # the context was shut down under spin_once
        pass


def enter_realtime(nodes: Sequence[Any]) -> str:
    """The process into the scheduling its environment asks for (jimi_common.realtime).

    Said once on stdout, with the nodes' names, when anything was asked for.
    """
    from jimi_common import realtime

    return realtime.enter_requested(', '.join(node.get_name() for node in nodes))


def spin(*nodes: Any, kind: str | None = None) -> None:
    """Spin the nodes (one context) on the suite's executor until shutdown or Ctrl-C.

    rclpy.spin's contract, as spin_executor's loop.
    """
    from jimi_common import heap

    context = nodes[0].context
    executor = make_executor(kind or executor_kind(), context=context)
    for node in nodes:
        executor.add_node(node)
    heap.settle()  # the nodes are built: no full collection of start-up objects while running
    enter_realtime(nodes)
    stop = threading.Event()
    if threading.current_thread() is threading.main_thread():
        # Ctrl-C ends the loop between callbacks: a KeyboardInterrupt raised inside one would
        # leave it half done (the EventsExecutor reports that as a FATAL callback error).
        signal.signal(signal.SIGINT, lambda *_: stop.set())
        signal.signal(signal.SIGTERM, lambda *_: stop.set())
    try:
        spin_executor(executor, context, stop)
    finally:
        executor.shutdown()


def run_node(
    factory: Callable[[], Any],
    args: list[str] | None = None,
    refuse: tuple[type[BaseException], ...] = (),
    name: str = '',
) -> int:
    """A node executable's main(), the Jazzy shape: init, build, spin, destroy, shut down.

    An exception of `refuse` raised while the node is built (a bad parameter, a missing
    optional dependency) is printed as one line `<name>: error: <reason>` and gives exit code
    2; Ctrl-C or an external shutdown end the spin normally (exit code 0).
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException

    from jimi_common import realtime

    label = name or getattr(factory, '__name__', 'node')
    try:
        realtime.requested()
    except ValueError as exc:
        print(f'{label}: error: {exc}', flush=True)
        return 2
    rclpy.init(args=args)
    try:
        node = factory()
    except refuse as exc:
        print(f'{label}: error: {exc}', flush=True)
        rclpy.try_shutdown()
        return 2
    try:
        spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0
