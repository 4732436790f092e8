"""Per-key rate limiting (pure): admit at most ``max_rate_hz`` events per second per key."""

import math

from jimi_bringup.launching.errors import ResolutionError

MAX_RATE_RANGE = (0.1, 10000.0)  # Hz


class Throttle:
    """Admits an event of a key when at least 1 / max_rate_hz s passed since its last one.

    Times are float seconds of one clock (the node clock: sim time works). A clock that jumps
    back (a simulator reset) re-arms the key instead of blocking it until time catches up.
    """

    def __init__(self, max_rate_hz: float) -> None:
        low, high = MAX_RATE_RANGE
        if not (math.isfinite(max_rate_hz) and low <= max_rate_hz <= high):
            raise ResolutionError(
                f'max_rate_hz={max_rate_hz} Hz is outside the allowed range [{low}, {high}] Hz'
            )
        self.period = 1.0 / max_rate_hz  # s
        self._last: dict[str, float] = {}

    def admit(self, key: str, now: float) -> bool:
        """True when an event of ``key`` at time ``now`` (s) may pass."""
        last = self._last.get(key)
        if last is None or now - last >= self.period or now < last:
            self._last[key] = now
            return True
        return False
