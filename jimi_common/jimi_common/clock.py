"""A node's clock in float seconds, cheaply: the 1 kHz callbacks read it several times a period.

rclpy's ``node.get_clock().now()`` builds a Time object through the C extension (~3.6 us on
the robot's computer). When the node's ROS clock is not following /clock it is the system
clock, which ``time.time_ns()`` reads in ~0.1 us; under ``use_sim_time`` the ROS clock is read
as before, so simulated time still works everywhere.
"""

from __future__ import annotations

import time
from typing import Any
import weakref

from rclpy.clock import ClockType

_SIM_TIME_RECHECK = 0.1  # how often a clock's use of /clock is re-read [s]
_sim_time: weakref.WeakKeyDictionary[Any, tuple[float, bool]] = weakref.WeakKeyDictionary()


def now_nanoseconds(node: Any) -> int:
    """The node clock now [ns] (use_sim_time aware).

    Whether the ROS clock follows /clock is re-read every 0.1 s (ros_time_is_active takes
    the clock's lock: ~1 us, several times a period): a use_sim_time switch takes effect
    within that.
    """
    clock = node.get_clock()
    if clock.clock_type != ClockType.ROS_TIME:
        return int(clock.now().nanoseconds)
    mono = time.monotonic()
    checked = _sim_time.get(clock)
    if checked is None or mono - checked[0] > _SIM_TIME_RECHECK:
        checked = _sim_time[clock] = (mono, bool(clock.ros_time_is_active))
    if checked[1]:
        return int(clock.now().nanoseconds)
    return time.time_ns()


def now_seconds(node: Any) -> float:
    """The node clock now [s] (use_sim_time aware; see now_nanoseconds)."""
    return now_nanoseconds(node) * 1e-9
