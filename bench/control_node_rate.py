"""centroidal_controller at 1 kHz in-process: steps run, overruns, step wall time.

    python bench/control_node_rate.py [--json] [--seconds 10]

A peer node publishes robot_state at 1 kHz (a standing-still state, so the controller runs its
flight branch; the stance QP cost is in bench/control_steps.py). The controller is armed and
runs its 1 kHz timer on the suite's executor (jimi_common.executor: the EventsExecutor), as
its main() does; `--executor single|multi` for rclpy's own executors, side by side.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
import sys
import threading
import time

import numpy as np
import rclpy
from rclpy.context import Context
from rclpy.qos import qos_profile_sensor_data

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from conftest import _claim_domain
from jimi_common.executor import make_executor, spin_executor
from jimi_control.centroidal_controller_node import CentroidalControllerNode
from jimi_control.conversions import estimate_to_thesis
from jimi_description.model import thesis_to_model
from jimi_msgs.msg import RobotState  # type: ignore[attr-defined]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument('--json', action='store_true')
    ap.add_argument('--seconds', type=float, default=10.0)
    ap.add_argument('--executor', choices=['events', 'multi', 'single'], default='events')
    args = ap.parse_args()
    domain, _fd = _claim_domain()
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    ctrl = CentroidalControllerNode(context=ctx)
    peer = rclpy.create_node('bench_peer', context=ctx)
    pub = peer.create_publisher(RobotState, 'robot_state', qos_profile_sensor_data)
    robot = ctrl.robot
    fields = estimate_to_thesis(
        thesis_to_model(-0.45, 0.45, 0.0, 0.0, 0.1, robot), np.zeros(5), robot
    )

    def publish() -> None:
        msg = RobotState()
        for k, x in fields.items():
            setattr(msg, k, x)
        msg.contact = RobotState.CONTACT_FLIGHT
        msg.header.stamp = ctrl.get_clock().now().to_msg()
        pub.publish(msg)

    peer.create_timer(1e-3, publish)
    ctrl.core.arm(True)
    ex = make_executor(args.executor, threads=2, context=ctx)
    ex.add_node(ctrl)
    ex.add_node(peer)

    def spin() -> None:
        try:
            spin_executor(ex, ctx)
        except RuntimeError:  # the executor shut down under it at the end
            return

    spinner = threading.Thread(target=spin, daemon=True)
    start = time.monotonic()
    spinner.start()
    time.sleep(args.seconds)
    wall = time.monotonic() - start
    steps = ctrl.step_count
    overruns = ctrl.core.status.step_overruns
    times = np.array(ctrl.step_times) * 1e3
    out = {
        'seconds': wall,
        'steps': steps,
        'expected_steps': int(wall * 1000),
        'steps_ratio': steps / (wall * 1000),
        'overruns': overruns,
        'overrun_pct': 100.0 * overruns / max(steps, 1),
        'step_p50_ms': float(np.percentile(times, 50)) if len(times) else float('nan'),
        'step_p99_ms': float(np.percentile(times, 99)) if len(times) else float('nan'),
        'safety_state': ctrl.core.status.safety_state,
        'executor': args.executor,
    }
    ex.shutdown()
    spinner.join(timeout=2.0)
    ctrl.destroy_node()
    peer.destroy_node()
    rclpy.try_shutdown(context=ctx)
    if args.json:
        print(json.dumps(out))
    else:
        for k, v in out.items():
            print(f'{k:16s} {v}')


if __name__ == '__main__':
    main()
