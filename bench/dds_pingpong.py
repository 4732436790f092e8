"""DDS ping-pong floor: round trip of a jimi_msgs/ActuatorState between two processes at 1 kHz.

This is the floor the closed-loop benchmark is compared against: the same message
type, sensor-data QoS, two separate processes, a 1 kHz timer, and the executor every node of
the suite spins on (jimi_common.executor: JIMI_EXECUTOR, the EventsExecutor by default).

    python bench/dds_pingpong.py [--seconds 10] [--json]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data

from jimi_common.executor import executor_kind, make_executor, spin
from jimi_msgs.msg import ActuatorState

sys.path.insert(0, os.path.dirname(__file__))
from common import emit, machine, summarize


class Pong(Node):
    """Echo every ping back."""

    def __init__(self) -> None:
        super().__init__('pong')
        self.pub = self.create_publisher(ActuatorState, 'bench/pong', qos_profile_sensor_data)
        self.create_subscription(
            ActuatorState, 'bench/ping', self.pub.publish, qos_profile_sensor_data
        )


class Ping(Node):
    """Send at 1 kHz, record the round trip of each reply."""

    def __init__(self, count: int) -> None:
        super().__init__('ping')
        self.count = count
        self.sent: dict[int, int] = {}
        self.rtt: list[float] = []
        self.seq = 0
        self.pub = self.create_publisher(ActuatorState, 'bench/ping', qos_profile_sensor_data)
        self.create_subscription(
            ActuatorState, 'bench/pong', self.on_pong, qos_profile_sensor_data
        )
        self.timer = self.create_timer(1e-3, self.tick)

    def tick(self) -> None:
        if self.seq >= self.count:
            return
        msg = ActuatorState(name='ping', sequence=self.seq)
        self.sent[self.seq] = time.perf_counter_ns()
        self.seq += 1
        self.pub.publish(msg)

    def on_pong(self, msg: ActuatorState) -> None:
        sent = self.sent.pop(msg.sequence, None)
        if sent is not None:
            self.rtt.append((time.perf_counter_ns() - sent) * 1e-9)


def run_pong() -> None:
    rclpy.init()
    node = Pong()
    try:
        spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def measure(seconds: float) -> dict:
    """Run the pong process and measure round trips for `seconds` at 1 kHz."""
    pong = subprocess.Popen([sys.executable, __file__, '--pong'])
    try:
        rclpy.init()
        node = Ping(count=1)
        executor = make_executor()
        executor.add_node(node)
        # Wait for discovery: until one ping comes back.
        deadline = time.monotonic() + 20.0
        while not node.rtt and time.monotonic() < deadline:
            node.count = node.seq + 1
            executor.spin_once(timeout_sec=0.05)
        if not node.rtt:
            raise RuntimeError('pong process never answered (discovery failed)')
        node.rtt.clear()
        node.sent.clear()
        start_seq = node.seq
        node.count = start_seq + int(seconds * 1000)
        end = time.monotonic() + seconds + 2.0
        while (node.seq < node.count or node.sent) and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.01)
        sent = node.count - start_seq
        result = summarize(node.rtt)
        result['sent'] = sent
        result['lost'] = sent - len(node.rtt)
        node.destroy_node()
        rclpy.try_shutdown()
        return result
    finally:
        pong.terminate()
        pong.wait(timeout=10)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seconds', type=float, default=10.0)
    parser.add_argument('--json', action='store_true')
    parser.add_argument('--pong', action='store_true', help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.pong:
        run_pong()
        return
    result = {
        'round_trip': measure(args.seconds),
        'executor': executor_kind(),
        'machine': machine(),
    }
    emit('dds_pingpong', result, args.json)


if __name__ == '__main__':
    main()
