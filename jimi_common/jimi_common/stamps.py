"""Float seconds <-> builtin_interfaces/Time, the one conversion every node package needs."""

from __future__ import annotations

import math

from builtin_interfaces.msg import Time


def to_time(seconds: float) -> Time:
    """builtin_interfaces/Time from float seconds (>= 0; negatives clamp to 0)."""
    if not math.isfinite(seconds) or seconds <= 0.0:
        return Time()
    sec = int(seconds)
    nanosec = round((seconds - sec) * 1e9)
    if nanosec >= 1_000_000_000:
        sec, nanosec = sec + 1, nanosec - 1_000_000_000
    return Time(sec=sec, nanosec=nanosec)


def from_time(stamp: Time) -> float:
    """Float seconds from builtin_interfaces/Time."""
    return stamp.sec + stamp.nanosec * 1e-9


def set_stamp(stamp: Time, seconds: float) -> None:
    """Write float seconds into an existing builtin_interfaces/Time (no allocation)."""
    if not math.isfinite(seconds) or seconds <= 0.0:
        stamp.sec, stamp.nanosec = 0, 0
        return
    sec = int(seconds)
    nanosec = min(round((seconds - sec) * 1e9), 999_999_999)
    stamp.sec, stamp.nanosec = sec, nanosec
