"""The buffer behind a live plot: samples per series from subscription callbacks (pure).

Thread-safe (callbacks run on the executor thread, drawing on the main thread). Each series
keeps its newest ``capacity`` samples; what falls off the end and what was not a number is
counted, never lost without a trace.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
import math
import threading

import numpy as np

from jimi_bringup.plotting.series import Series


class LiveBuffer:
    """Newest samples (stamp [ns], value) of each named series."""

    def __init__(self, names: Sequence[str], capacity: int = 200_000) -> None:
        if capacity < 1:
            raise ValueError(f'capacity = {capacity}: must be >= 1')
        if len(set(names)) != len(names):
            raise ValueError(f'duplicate series names: {list(names)}')
        self.names = list(names)
        self.capacity = capacity
        self._data: dict[str, deque[tuple[int, float]]] = {
            n: deque(maxlen=capacity) for n in self.names
        }
        self.received: dict[str, int] = dict.fromkeys(self.names, 0)
        self.not_numeric: dict[str, int] = dict.fromkeys(self.names, 0)
        self._lock = threading.Lock()

    def add(self, name: str, stamp_ns: int, value: object) -> None:
        """Append one sample; a value that is not a real number is counted and skipped."""
        with self._lock:
            self.received[name] += 1
            if isinstance(value, bool):
                number = float(value)
            elif isinstance(value, int | float | np.integer | np.floating):
                number = float(value)
            else:
                self.not_numeric[name] += 1
                return
            if math.isinf(number):
                self.not_numeric[name] += 1
                return
            self._data[name].append((int(stamp_ns), number))

    @property
    def overflowed(self) -> dict[str, int]:
        """Samples that fell off the front of each full buffer."""
        with self._lock:
            return {
                n: max(0, self.received[n] - self.not_numeric[n] - len(d))
                for n, d in self._data.items()
            }

    def series(self) -> list[Series]:
        """Snapshot of every series, times [s] relative to the earliest buffered sample."""
        with self._lock:
            snap = {n: list(d) for n, d in self._data.items()}
        firsts = [d[0][0] for d in snap.values() if d]
        t0 = min(firsts) if firsts else 0
        out = []
        for name in self.names:
            stamps = np.array([s for s, _ in snap[name]], dtype=np.int64)
            values = np.array([v for _, v in snap[name]], dtype=np.float64)
            out.append(Series(name, (stamps - t0).astype(np.float64) * 1e-9, values))
        return out
