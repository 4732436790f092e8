"""Keep Python's cyclic garbage collector out of the 1 kHz loop.

CPython's full collection (generation 2) walks every tracked object the process holds. A node
process holds hundreds of thousands of them once rclpy, numpy, Pinocchio, numba and the message
types are imported, so one full collection stops every thread of the process for 40-100 ms
(measured on the real-time graph: board_emulator 52-98 ms, the jimi_robot container 43-73 ms,
each every ~15 s), which is 40-100 missed board periods and a command timeout on the boards.

`settle()` runs once a process has built its nodes, just before it spins: it collects what
start-up left behind and then freezes the survivors (`gc.freeze`, Python >= 3.7), so later
collections walk only the objects made since. Reference counting still frees everything
without cycles at once; the collector stays enabled for the cycles made while running.
"""

from __future__ import annotations

import gc


def settle() -> int:
    """Collect start-up garbage and exclude the survivors from later collections.

    Returns how many objects are frozen. Call it after the nodes are built (their imports,
    models and compiled caches loaded); calling it again also freezes what came since.
    """
    gc.collect()
    gc.freeze()
    return gc.get_freeze_count()
