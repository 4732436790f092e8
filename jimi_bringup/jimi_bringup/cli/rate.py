"""Message-rate statistics of ``jimi topic hz`` (pure; times in float seconds)."""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
import math


@dataclass(frozen=True)
class RateReport:
    """Statistics of the inter-arrival periods in the window."""

    rate: float  # mean rate [Hz] = 1 / mean period
    min_period: float  # [s]
    max_period: float  # [s]
    std_period: float  # population standard deviation of the period [s]
    window: int  # number of periods the figures are over

    def format(self) -> str:
        """The two lines ``ros2 topic hz`` prints."""
        return (
            f'average rate: {self.rate:.3f}\n'
            f'\tmin: {self.min_period:.3f}s max: {self.max_period:.3f}s '
            f'std dev: {self.std_period:.5f}s window: {self.window + 1}'
        )


class RateMeter:
    """Keeps the last ``window`` inter-arrival periods of a stream of arrival times."""

    def __init__(self, window: int = 10000) -> None:
        if window < 1:
            raise ValueError(f'window = {window} must be >= 1 (number of periods)')
        self.window = window
        self._periods: deque[float] = deque(maxlen=window)
        self._last: float | None = None
        self.count = 0  # messages seen
        self.out_of_order = 0  # arrivals with a time <= the previous one (clock jumps), skipped

    def add(self, t: float) -> None:
        """Record one arrival at time ``t`` [s]."""
        self.count += 1
        if self._last is not None:
            period = t - self._last
            if period <= 0.0:
                self.out_of_order += 1
                self._last = t
                return
            self._periods.append(period)
        self._last = t

    def report(self) -> RateReport | None:
        """The statistics, or None before two messages have arrived."""
        n = len(self._periods)
        if n == 0:
            return None
        mean = math.fsum(self._periods) / n
        var = math.fsum((p - mean) ** 2 for p in self._periods) / n
        return RateReport(1.0 / mean, min(self._periods), max(self._periods), math.sqrt(var), n)
