"""Probes the three-host test runs inside a namespace: `python lab_probes.py hops|stranger S`.

- hops: prints `hops N` each time controller/status reports a new hop count, for S seconds.
- stranger: for S seconds, what a participant that is not one of the lab's hosts can reach of
  the robot: the topics and services it discovers, controller/status messages received,
  subscribers its actuators/hip/command publisher matched, whether motor_board_driver/arm
  answered; one JSON line at the end.
"""

from __future__ import annotations

import json
import sys
import time

import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from std_srvs.srv import SetBool

from jimi_msgs.msg import ActuatorCommand, ControllerStatus  # type: ignore[attr-defined]


def hops(seconds: float) -> None:
    rclpy.init()
    node = rclpy.create_node('lab_hops_probe')
    last = [-1]

    def on(msg) -> None:
        if msg.hop_count != last[0]:
            last[0] = int(msg.hop_count)
            print(f'hops {last[0]}', flush=True)

    reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    node.create_subscription(ControllerStatus, 'controller/status', on, reliable)
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.2)


def stranger(seconds: float) -> None:
    rclpy.init()
    node = rclpy.create_node('lab_stranger')
    received = []
    reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    node.create_subscription(ControllerStatus, 'controller/status', received.append, reliable)
    command = node.create_publisher(
        ActuatorCommand, 'actuators/hip/command', qos_profile_sensor_data
    )
    arm = node.create_client(SetBool, 'motor_board_driver/arm')
    answered = None
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.2)
        command.publish(ActuatorCommand(name='hip'))
        if arm.service_is_ready() and answered is None:
            future = arm.call_async(SetBool.Request(data=True))
            rclpy.spin_until_future_complete(node, future, timeout_sec=5.0)
            answered = future.result().message if future.done() else 'no answer'
    own = {'/rosout', '/parameter_events', '/controller/status', '/actuators/hip/command'}
    topics = sorted(t for t, _ in node.get_topic_names_and_types() if t not in own)
    own_services = ('/lab_stranger/', '/motor_board_driver/arm')  # its own, and its client's
    services = sorted(
        s for s, _ in node.get_service_names_and_types() if not s.startswith(own_services)
    )
    print(json.dumps({
        'topics': topics,
        'services': services,
        'status_received': len(received),
        'command_subscribers': command.get_subscription_count(),
        'arm_ready': arm.service_is_ready(),
        'arm_answer': answered,
    }), flush=True)  # fmt: skip


if __name__ == '__main__':
    {'hops': hops, 'stranger': stranger}[sys.argv[1]](float(sys.argv[2]))
