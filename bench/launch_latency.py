"""Launcher figures: description resolution time, launch-to-first-message time, and the latency
a composed container saves (heartbeat -> relay -> this process, composed vs separate processes).

    python bench/launch_latency.py [--json] [--quick] [--samples N] [--starts N]

Runs in a private ROS domain (ROS_DOMAIN_ID from the environment, else 199) on localhost.
"""

import argparse
import json
import os
from pathlib import Path
import signal
import statistics
import subprocess
import sys
import tempfile
import textwrap
import threading
import time

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from std_msgs.msg import String

from jimi_bringup.launching.description import load_description
from jimi_bringup.launching.packages import find_launch_file
from jimi_bringup.launching.resolve import resolve


def pct(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, round(q * (len(ordered) - 1)))]


def bench_resolve(n: int) -> dict[str, float]:
    path = find_launch_file('robot')
    assert path is not None
    times = []
    for i in range(n):
        t0 = time.perf_counter()
        resolve(load_description(path), {'source': ('sim_udp', 'sim', 'hardware')[i % 3]})
        times.append((time.perf_counter() - t0) * 1e3)
    return {'median_ms': statistics.median(times), 'p99_ms': pct(times, 0.99)}


class Probe:
    """Receives std_msgs/String in this process; records (receive ns, text)."""

    def __init__(self, topic: str) -> None:
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('bench_probe', context=self.context)
        self.received: list[tuple[int, str]] = []
        self.node.create_subscription(String, topic, self._on, 100)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.thread.start()

    def _on(self, msg: String) -> None:
        self.received.append((time.monotonic_ns(), msg.data))

    def close(self) -> None:
        self.executor.shutdown()
        self.thread.join(timeout=10.0)  # no spinning thread left when the context goes
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def launch(path: Path, *args: str) -> subprocess.Popen[bytes]:
    return subprocess.Popen(
        [sys.executable, '-m', 'jimi_bringup.cli.main', 'launch', str(path), *args],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )


def stop(proc: subprocess.Popen[bytes]) -> None:
    proc.send_signal(signal.SIGINT)
    try:
        proc.wait(timeout=30)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


NODES = """
launch:
{nodes}
"""
COMPOSED = """
launch:
  - arg: {name: compose, default: 'true'}
  - let: {name: jimi_container, value: "$(if $(var compose) box)"}
  - node: {pkg: jimi_bringup, exec: heartbeat, name: beat, param: [{name: period, value: 0.01}]}
  - node: {pkg: jimi_bringup, exec: relay, name: echo, remap: [{from: input, to: heartbeat}]}
"""


def bench_first_message(tmp: Path, n_nodes: int, starts: int) -> dict[str, float]:
    """Wall time from `jimi launch` to the first message of EVERY node reaching us."""
    nodes = '\n'.join(
        f'  - node: {{pkg: jimi_bringup, exec: heartbeat, name: hb{i}, '
        f'param: [{{name: period, value: 0.05}}]}}'
        for i in range(n_nodes)
    )
    path = tmp / f'first_{n_nodes}.launch.yaml'
    path.write_text(NODES.format(nodes=nodes))
    probe = Probe('/heartbeat')
    times = []
    try:
        for _ in range(starts):
            probe.received.clear()
            t0 = time.monotonic_ns()
            proc = launch(path)
            while time.monotonic_ns() - t0 < 60e9:
                seen = {text.split()[0] for _, text in list(probe.received)}
                if len(seen) == n_nodes:
                    break
                time.sleep(0.01)
            times.append((time.monotonic_ns() - t0) / 1e9)
            stop(proc)
            time.sleep(0.5)
    finally:
        probe.close()
    return {'median_s': statistics.median(times), 'max_s': max(times)}


def bench_latency(tmp: Path, compose: str, samples: int) -> dict[str, float]:
    """heartbeat (send stamp) -> relay -> probe latency, composed or as separate processes."""
    path = tmp / 'composed.launch.yaml'
    path.write_text(textwrap.dedent(COMPOSED))
    probe = Probe('/output')
    proc = launch(path, f'compose:={compose}')
    try:
        deadline = time.monotonic() + 120.0
        while len(probe.received) < samples + 100 and time.monotonic() < deadline:
            time.sleep(0.05)
    finally:
        stop(proc)
        probe.close()
    # '/echo <pid> /beat <count> <pid> <send ns>'; skip the first 100 (discovery, warm-up).
    lat = [(t - int(text.split()[5])) / 1e3 for t, text in probe.received[100:]]
    if not lat:
        raise RuntimeError('no relayed message received')
    return {'median_us': statistics.median(lat), 'p99_us': pct(lat, 0.99), 'n': len(lat)}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--json', action='store_true', help='print one JSON object')
    parser.add_argument('--samples', type=int, default=1000, help='latency samples per mode')
    parser.add_argument('--starts', type=int, default=3, help='launches per start-up figure')
    parser.add_argument('--quick', action='store_true', help='300 samples, 1 start')
    args = parser.parse_args()
    if args.quick:
        args.samples, args.starts = 300, 1
    os.environ.setdefault('ROS_DOMAIN_ID', '199')
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        result = {
            'launch_resolve_robot_yaml': bench_resolve(60),
            'launch_first_message_1_node': bench_first_message(tmp, 1, args.starts),
            'launch_first_message_4_nodes': bench_first_message(tmp, 4, args.starts),
            'launch_relay_latency_separate': bench_latency(tmp, 'false', args.samples),
            'launch_relay_latency_composed': bench_latency(tmp, 'true', args.samples),
        }
    sep = result['launch_relay_latency_separate']
    com = result['launch_relay_latency_composed']
    result['launch_ratio_composed_over_separate'] = {
        'median': com['median_us'] / sep['median_us'],
        'p99': com['p99_us'] / sep['p99_us'],
    }
    if args.json:
        print(json.dumps(result))
        return 0
    print(f'{"figure":32} {"value":>40}')
    for name, values in result.items():
        text = ', '.join(f'{k} {v:.3g}' for k, v in values.items())
        print(f'{name:32} {text:>40}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
