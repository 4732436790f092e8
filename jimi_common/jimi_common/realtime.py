"""Real-time scheduling of a node's process (SCHED_FIFO), asked for through the environment.

On the robot's computer the 1 kHz chain shares two cores with the recorder, the user's plots
and, in simulation, the simulator or the board emulator. Under the default scheduler a
callback that becomes ready waits for its turn behind whatever else runs; under SCHED_FIFO it
preempts every normal process at once (the middleware's threads included, which is what
ros2_control's controller manager does for its loop). `jimi launch robot realtime:=true`
asks for it: the launch configuration `jimi_realtime_priority` puts `JIMI_REALTIME_PRIORITY`
in the environment of every node after it (composed or alone), and the node's process enters
SCHED_FIFO at that priority once its nodes are built (executor.run_node, the container): the
start-up work (imports, model building, compiling) runs at normal priority, the spin in real
time. Every thread the process has then is switched, and the threads it starts later inherit
the policy from the thread that starts them.

Where the system refuses (no CAP_SYS_NICE, RLIMIT_RTPRIO 0, a container without the
capability) the process runs under the normal scheduler and says so; it never fails for it.
"""

from __future__ import annotations

from collections.abc import Mapping
import os
import sys
from typing import TextIO

ENV_PRIORITY = 'JIMI_REALTIME_PRIORITY'
MAX_PRIORITY = 99  # SCHED_FIFO's range is 1..99 on Linux
# The priorities of `jimi launch robot realtime:=true` (robot.launch.yaml; docs/launch.md)
DEVICE_PRIORITY = 60  # the board emulator: it stands for hardware with its own clock
GRAPH_PRIORITY = 50  # the hardware-side graph, the container jimi_robot
RECORDER_PRIORITY = 45  # a bag must not lose what the graph publishes
SIMULATOR_PRIORITY = 40  # the clock (sim time): a late step slows time, nothing else


def requested(environ: Mapping[str, str] | None = None) -> int:
    """The SCHED_FIFO priority the environment asks for (0 = none).

    Raises ValueError naming the variable and the allowed range for anything else.
    """
    text = (os.environ if environ is None else environ).get(ENV_PRIORITY, '').strip()
    if not text:
        return 0
    try:
        priority = int(text)
    except ValueError:
        priority = -1
    if not 0 <= priority <= MAX_PRIORITY:
        raise ValueError(
            f'{ENV_PRIORITY}={text!r}: allowed an integer 0..{MAX_PRIORITY} '
            '(0 = normal scheduling)'
        )
    return priority


def _threads() -> list[int]:
    try:
        return [int(tid) for tid in os.listdir('/proc/self/task')]
    except OSError:  # no procfs: the calling thread alone
        return [0]


def enter(priority: int) -> str:
    """Switch every thread of this process to SCHED_FIFO at `priority`; the policy in words.

    0 leaves the scheduling alone ('normal'). A refusal is reported in the returned text
    ('normal (SCHED_FIFO 50 refused: Operation not permitted)'), not raised.
    """
    if priority <= 0:
        return 'normal'
    param = os.sched_param(min(priority, MAX_PRIORITY))
    switched = 0
    for tid in _threads():
        try:
            os.sched_setscheduler(tid, os.SCHED_FIFO, param)
            switched += 1
        except ProcessLookupError:  # the thread ended meanwhile
            continue
        except OSError as exc:
            return f'normal (SCHED_FIFO {priority} refused: {exc.strerror})'
    return f'SCHED_FIFO {priority} ({switched} threads)'


def enter_requested(
    label: str = '', stream: TextIO | None = None, environ: Mapping[str, str] | None = None
) -> str:
    """`enter` at the environment's priority (ValueError on a malformed one).

    When a priority was asked for and `label` is given, the outcome is said once on `stream`
    (default stdout): `<label>: scheduling SCHED_FIFO 50 (19 threads)`.
    """
    wanted = requested(environ)
    outcome = enter(wanted)
    if wanted and label:
        print(f'{label}: scheduling {outcome}', file=stream or sys.stdout, flush=True)
    return outcome


def policy() -> str:
    """The calling thread's scheduling in words ('SCHED_FIFO 50' or 'normal')."""
    if os.sched_getscheduler(0) == os.SCHED_FIFO:
        return f'SCHED_FIFO {os.sched_getparam(0).sched_priority}'
    return 'normal'
