"""When robot_state_estimator publishes robot_state, and the periodic check that covers silence.

Published right after a joint sample (lowest latency, and independent of how the executor
schedules timers under load), at most `rate`; a check every period publishes while the joints
are silent (then STATUS_JOINTS_STALE). Under sim time (lockstep) the check publishes at every
period: the rate check reads a /clock that can lag the samples, and a lockstep simulation
waits for robot_state before it steps. On wall time it would only compete with the composed
I/O loop for the interpreter.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from jimi_common import intra_process as ipc
from jimi_common import io_loop


class PublishSchedule:
    """Publication times of robot_state in node time [s]."""

    def __init__(self, rate: float, joints_timeout: float):
        """rate: the most publications per second [Hz]; joints_timeout: their staleness [s]."""
        self.period = 1.0 / rate
        self.last_pub = -float('inf')
        self.last_joints = -float('inf')  # node time of the newest joint sample [s]
        # the check publishes once the joints are silent for half their staleness limit
        self.silent_after = max(self.period, 0.5 * joints_timeout)

    def silent(self, t: float) -> bool:
        """The joints are silent at t (or the clock went back)."""
        return t - self.last_joints > self.silent_after or t < self.last_joints

    def due(self, t: float) -> bool:
        """Not published recently (a sim clock reset makes t go back: publish)."""
        return not (t - self.last_pub < 0.9 * self.period and t >= self.last_pub)


def every_period(node: Any, period: float, callback: Callable[[], None]) -> Callable[[], None]:
    """Run callback every period [s] under the node's lock; returns what stops it (destroy).

    Composed on wall time, on the container's I/O loop, which runs the joint callbacks anyway:
    an executor timer at `rate` would wake a second thread 500 times a second to fight the loop
    for the interpreter. Else a timer of the node's default (mutually exclusive) group: the
    core is not thread-safe.
    """
    loop = io_loop.loop_for(node.context)
    if loop is None or node.get_parameter('use_sim_time').value:
        ipc.create_timer(node, period, callback)
        return lambda: None
    lock = ipc.node_lock(node)

    def check(_now: float) -> None:
        with lock:
            callback()

    duty = loop.add_periodic(period, check)
    return lambda: loop.remove_periodic(duty)
