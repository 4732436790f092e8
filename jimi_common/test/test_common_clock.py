"""now_seconds is the node clock: the system clock, or /clock under use_sim_time."""

import time

import rclpy
from rclpy.context import Context
from rclpy.parameter import Parameter
from rclpy.time import Time

from jimi_common.clock import now_seconds


def test_now_seconds_follows_the_node_clock_in_both_modes():
    context = Context()
    rclpy.init(context=context)
    try:
        node = rclpy.create_node('clock_probe', context=context)
        before = time.time()
        t = now_seconds(node)
        assert before - 1e-3 <= t <= time.time() + 1e-3
        assert abs(t - node.get_clock().now().nanoseconds * 1e-9) < 1e-2
        node.set_parameters([Parameter('use_sim_time', Parameter.Type.BOOL, True)])
        node.get_clock().set_ros_time_override(Time(seconds=12.5))
        time.sleep(0.15)  # the switch is seen within 0.1 s
        assert now_seconds(node) == 12.5
        node.destroy_node()
    finally:
        rclpy.shutdown(context=context)
