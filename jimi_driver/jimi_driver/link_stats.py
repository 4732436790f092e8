"""Per-board link bookkeeping: sequence gaps, duplicates, reordering, rate, latency, silence.

Pure; times are float seconds of a monotonic clock. `SequenceTracker.classify` decides for each
STATUS whether it is new (published) or not (a duplicate, or older than the newest one already
published: publishing it would make the state stream go back in time).

Loss accounting: a gap of k missing sequence numbers counts k as lost; a missing packet that
arrives later is counted as reordered and taken off the lost count, so `lost` is what never
arrived (within the recovery window of `window` sequence numbers).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
import enum

import numpy as np

from jimi_hardware.protocol import sequence_delta


class Arrival(enum.Enum):
    """How one STATUS relates to the ones before it."""

    FIRST = 'first'  # first packet of a session
    NEXT = 'next'  # sequence = last + 1
    AFTER_GAP = 'after_gap'  # sequence > last + 1: packets missing in between
    DUPLICATE = 'duplicate'  # already seen
    LATE = 'late'  # older than the newest seen, not seen before (reordered)
    RESTART = 'restart'  # sequence jumped back by more than the window: board restarted

    @property
    def publish(self) -> bool:
        """The sample is new and must be published."""
        return self in _PUBLISHED


_PUBLISHED = frozenset((Arrival.FIRST, Arrival.NEXT, Arrival.AFTER_GAP, Arrival.RESTART))


@dataclass
class SequenceTracker:
    """Classifies sequence numbers (u32, wrapping) of one board's session."""

    window: int = 4096  # how far back a late packet is still recognised [packets]
    last: int | None = None
    accepted: int = 0
    lost: int = 0
    gaps: int = 0
    duplicates: int = 0
    reordered: int = 0
    restarts: int = 0
    _missing: set[int] = field(default_factory=set)
    _missing_order: deque[int] = field(default_factory=deque)

    def reset(self) -> None:
        """Forget the session (new session opened)."""
        self.last = None
        self._missing.clear()
        self._missing_order.clear()

    def classify(self, sequence: int) -> Arrival:
        """Classify one received sequence number and update the counters."""
        if self.last is None:
            self.last = sequence
            self.accepted += 1
            return Arrival.FIRST
        delta = sequence_delta(sequence, self.last)
        if delta == 1:
            self.last = sequence
            self.accepted += 1
            return Arrival.NEXT
        if delta > 1:
            missing = delta - 1
            self.lost += missing
            self.gaps += 1
            for k in range(1, min(missing, self.window) + 1):
                seq = (self.last + k) & 0xFFFFFFFF
                self._missing.add(seq)
                self._missing_order.append(seq)
            while len(self._missing_order) > self.window:
                self._missing.discard(self._missing_order.popleft())
            self.last = sequence
            self.accepted += 1
            return Arrival.AFTER_GAP
        if delta == 0:
            self.duplicates += 1
            return Arrival.DUPLICATE
        if -delta > self.window:
            self.restarts += 1
            self.reset()
            self.last = sequence
            self.accepted += 1
            return Arrival.RESTART
        if sequence in self._missing:
            self._missing.discard(sequence)
            self.lost -= 1
            self.reordered += 1
            return Arrival.LATE
        self.duplicates += 1  # older and already seen
        return Arrival.DUPLICATE

    @property
    def loss_fraction(self) -> float:
        """Fraction lost / (accepted + lost); 0 when nothing was expected yet."""
        expected = self.accepted + self.lost
        return self.lost / expected if expected else 0.0


class RateMeter:
    """Received rate over a sliding window [Hz]."""

    def __init__(self, window: float = 1.0) -> None:
        """`window` [s] > 0."""
        if window <= 0.0:
            raise ValueError(f'rate window = {window} s: must be > 0')
        self.window = window
        self._times: deque[float] = deque()

    def tick(self, t: float) -> None:
        """One event at time t [s]."""
        self._times.append(t)
        cutoff = t - self.window
        while self._times and self._times[0] < cutoff:
            self._times.popleft()

    def rate(self, now: float) -> float:
        """Events per second over the last window ending at now [Hz].

        Safe to call from another thread than `tick`: it counts a snapshot (tuple() copies
        the deque atomically under the GIL; iterating the live deque while it is appended to
        raises "deque mutated during iteration").
        """
        cutoff = now - self.window
        times = tuple(self._times)
        return sum(1 for t in times if t >= cutoff) / self.window


class LatencyMeter:
    """Ring buffer of latencies [s] with percentile summaries."""

    def __init__(self, size: int = 4096) -> None:
        """Keep the last `size` values."""
        self._values = np.zeros(size)
        self._count = 0
        self.maximum = 0.0  # [s], since start

    def add(self, latency: float) -> None:
        """Record one latency [s]."""
        self._values[self._count % self._values.size] = latency
        self._count += 1
        if latency > self.maximum:
            self.maximum = latency

    def percentiles(self, *q: float) -> list[float]:
        """Percentiles q in [0, 100] of the stored values [s]; NaN when empty."""
        n = min(self._count, self._values.size)
        if n == 0:
            return [float('nan')] * len(q)
        return [float(v) for v in np.percentile(self._values[:n], q)]


class BoardClock:
    """Maps board time to host time: offset = min over recent samples of (host - board).

    The minimum tracks the fastest transport seen; it is relaxed upwards by `drift` [s/s] so
    that a board clock running slow relative to the host is followed. A new, lower minimum is
    slewed in at `slew` [s/s] of board time instead of stepped, so the mapped times stay
    increasing (an estimator rejects a stamp that goes back; steps of 1.7 ms seen under load
    made it drop samples). While it slews, a mapped time can be later than its receipt by at
    most the correction still to go.
    """

    def __init__(self, drift: float = 1e-4, slew: float = 0.1) -> None:
        """`drift` [s/s]: how fast the offset may grow; `slew` [s/s]: how fast it may fall."""
        self.drift = drift
        self.slew = slew
        self.offset: float | None = None
        self._last_host = 0.0
        self._last_board = 0.0

    def reset(self) -> None:
        """Forget the mapping (board restarted)."""
        self.offset = None

    def host_time(self, board_time: float, host_time: float) -> float:
        """Host time [s] at which the board took the sample (increasing with board_time)."""
        sample = host_time - board_time
        if self.offset is None:
            self.offset = sample
        else:
            target = min(self.offset + self.drift * (host_time - self._last_host), sample)
            floor = self.offset - self.slew * max(board_time - self._last_board, 0.0)
            self.offset = max(target, floor)
        self._last_host = host_time
        self._last_board = board_time
        return board_time + self.offset
