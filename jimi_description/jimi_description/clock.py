"""A node's clock in float seconds, cheaply: the 1 kHz callbacks read it several times a period.

rclpy's ``node.get_clock().now()`` builds a Time object through the C extension (~3.6 us on
the robot's computer). When the node's ROS clock is not following /clock it is the system
clock, which ``time.time_ns()`` reads in ~0.1 us; under ``use_sim_time`` the ROS clock is read
as before, so simulated time still works everywhere.
"""

from __future__ import annotations

import time
from typing import Any

from rclpy.clock import ClockType


def now_seconds(node: Any) -> float:
    """The node clock now [s] (use_sim_time aware)."""
    clock = node.get_clock()
    if clock.clock_type == ClockType.ROS_TIME and not clock.ros_time_is_active:
        return time.time_ns() * 1e-9
    return clock.now().nanoseconds * 1e-9
