"""The QoS profiles of the graph contract, defined once (CONTRIBUTING.md, "The topic graph").

- SENSOR: the high-rate streams (states, estimates, poses, torque commands): best effort, the
  newest few samples; a late sample is worth less than the next one.
- COMMAND: actuator commands, depth 1: only the newest command is ever acted on, nothing
  queues behind a slow reader.
- RELIABLE: low-rate control and status topics (cmd_vel, controller/status, diagnostics).
- LATCHED: reliable + transient local, depth 1 (estop, robot_description, /tf_static): a late
  subscriber gets the last value.
"""

from __future__ import annotations

from rclpy.qos import (
    DurabilityPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)

SENSOR = qos_profile_sensor_data
COMMAND = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
LATCHED = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)
