"""Bag recording benchmarks: the MCAP writer alone, and `jimi bag record` of live 1 kHz streams.

    python bench/bag_record.py [--seconds 5] [--quick] [--json]

1. writer: rosbags Writer (MCAP, version 9) writing serialized jimi_msgs/ActuatorState,
   no DDS: per-message write cost (median / p99 of batches of 1000) and messages/s.
2. live: two 1 kHz ActuatorState streams (hip, knee; sensor-data QoS, best effort) published by
   this process, recorded by a `jimi bag record` child process (a separate process, as in use);
   messages sent / written / known lost, the written ratio, and the recorder's CPU per message
   on the EventsExecutor (its default) and the SingleThreadedExecutor (JIMI_EXECUTOR=single),
   interleaved, two rounds each, as a ratio.
3. read: `bag_info` and a full rosbags read-back of the live bag (messages/s).
4. play: BagPlayer republishing the live bag (2 kHz aggregate) at rate 1: lateness of each
   publish against the recorded schedule (median / p99) and wall duration / bag duration.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import signal
import statistics
import subprocess
import sys
import tempfile
import time

from rclpy.qos import qos_profile_sensor_data
from rclpy.serialization import serialize_message
from rosbags.rosbag2 import Reader, StoragePlugin, Writer

from jimi_bringup.bag.info import bag_info
from jimi_bringup.bag.player import BagPlayer
from jimi_bringup.bag.typestore import workspace_typestore
from jimi_bringup.cli.graph import CliNode
from jimi_bringup.cli.testing import jimi_argv, wait_until
from jimi_msgs.msg import ActuatorState

sys.path.insert(0, os.path.dirname(__file__))
from common import cpu_seconds, emit, machine, summarize


def bench_writer(n: int, tmp: Path) -> dict:
    """Per-message cost of the MCAP writer for serialized ActuatorState."""
    store = workspace_typestore()
    raw = serialize_message(ActuatorState(name='hip', rotor_angle=1.0))
    batch = 1000
    per_msg = []
    t_start = time.perf_counter()
    with Writer(tmp / 'writer', version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection(
            '/actuators/hip/state', 'jimi_msgs/msg/ActuatorState', typestore=store
        )
        for b in range(n // batch):
            t0 = time.perf_counter()
            for i in range(batch):
                writer.write(conn, (b * batch + i) * 1_000_000, raw)
            per_msg.append((time.perf_counter() - t0) / batch)
    total = time.perf_counter() - t_start
    return {
        'messages': n,
        'message_bytes': len(raw),
        'write_per_msg': summarize(per_msg),
        'msgs_per_s': n / total,
    }


def bench_live(
    seconds: float, tmp: Path, env: dict[str, str], executor: str = 'events', run: int = 0
) -> tuple[dict, Path]:
    """Two 1 kHz sensor-data streams recorded by a `jimi bag record` process.

    executor: the recorder's (JIMI_EXECUTOR); its CPU per written message is measured over
    the publishing window only (start-up and closing excluded).
    """
    bag = tmp / f'live_{executor}_{run}'
    topics = ['/actuators/hip/state', '/actuators/knee/state']
    log_path = tmp / f'record_{executor}_{run}.log'
    log = log_path.open('w')
    rec = subprocess.Popen(
        jimi_argv('bag', 'record', '-o', str(bag), *topics),
        stdout=log,
        stderr=log,
        env=env | {'JIMI_EXECUTOR': executor},
    )
    cli = CliNode('bench_bag_publisher')
    pubs = [cli.node.create_publisher(ActuatorState, t, qos_profile_sensor_data) for t in topics]
    matched = wait_until(lambda: all(p.get_subscription_count() for p in pubs), timeout=60.0)
    time.sleep(0.5)
    sent = 0
    lateness = []
    period = 1e-3
    cpu0 = cpu_seconds(rec.pid)
    t0 = time.monotonic()
    next_t = t0
    while time.monotonic() - t0 < seconds:
        for name, pub in zip(('hip', 'knee'), pubs, strict=True):
            pub.publish(ActuatorState(name=name, sequence=sent))
        sent += 1
        next_t += period
        delay = next_t - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        else:
            lateness.append(-delay)
    achieved = sent / (time.monotonic() - t0)
    time.sleep(1.0)
    recorder_cpu = cpu_seconds(rec.pid) - cpu0
    cli.close()
    rec.send_signal(signal.SIGINT)
    rec.wait(timeout=60)
    log.close()
    report = log_path.read_text()
    info = bag_info(bag)
    written = sum(t.count for t in info.topics)
    lost = 0
    for line in report.splitlines():
        if line.strip().startswith('total:'):
            lost = int(line.split(',')[1].split()[0])
    return {
        'matched': matched,
        'publish_rate_hz_per_topic': achieved,
        'sent': 2 * sent,
        'written': written,
        'known_lost': lost,
        'written_ratio': written / max(1, 2 * sent),
        'publisher_late_ticks': len(lateness),
        'recorder_executor': executor,
        'recorder_cpu_us_per_msg': 1e6 * recorder_cpu / max(1, written),
    }, bag


def bench_read(bag: Path) -> dict:
    """bag_info and a full read of the bag."""
    t0 = time.perf_counter()
    info = bag_info(bag)
    t_info = time.perf_counter() - t0
    t0 = time.perf_counter()
    count = 0
    with Reader(bag) as reader:
        for _ in reader.messages():
            count += 1
    t_read = time.perf_counter() - t0
    return {
        'info_s': t_info,
        'messages': count,
        'read_msgs_per_s': count / t_read if t_read else float('nan'),
        'bag_bytes': info.size,
    }


def bench_play(bag: Path) -> dict:
    """Timing of BagPlayer against the recorded schedule (no subscriber: publish cost only)."""
    lateness: list[float] = []

    def on_publish(_topic: str, _stamp: int, late: float) -> None:
        lateness.append(late)

    info = bag_info(bag)
    t0 = time.monotonic()
    summary = BagPlayer(bag, rate=1.0).run(on_publish)
    wall = time.monotonic() - t0
    return {
        'published': sum(summary.published.values()),
        'lateness': summarize(lateness),
        'wall_over_bag_duration': wall / info.duration if info.duration else float('nan'),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seconds', type=float, default=5.0)
    parser.add_argument('--quick', action='store_true', help='2 s live, 20k writer messages')
    parser.add_argument('--json', action='store_true')
    args = parser.parse_args()
    seconds = 2.0 if args.quick else args.seconds
    n = 20_000 if args.quick else 100_000
    env = dict(os.environ)
    env.setdefault('ROS_DOMAIN_ID', '142')
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    os.environ.update({k: env[k] for k in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE')})
    with tempfile.TemporaryDirectory(prefix='jimi_bench_bag_') as tmpdir:
        tmp = Path(tmpdir)
        writer = bench_writer(n, tmp)
        # The recorder on each executor, interleaved (two rounds): CPU per message side by side.
        runs: dict[str, list[dict]] = {'events': [], 'single': []}
        for run in range(2):
            for kind, results in runs.items():
                live, bag = bench_live(seconds, tmp, env, kind, run)
                if not live['matched']:
                    raise SystemExit(f'bag_record: the {kind} recorder never matched; see {tmp}')
                results.append(live)
        live, bag = runs['events'][-1], tmp / 'live_events_1'
        cpu = {
            kind: statistics.median(r['recorder_cpu_us_per_msg'] for r in results)
            for kind, results in runs.items()
        }
        read = bench_read(bag)
        play = bench_play(bag)
    result = {
        'machine': machine(),
        'writer': writer,
        'live_2x1kHz': live,
        'live_2x1kHz_single_executor': runs['single'][-1],
        'recorder_cpu_us_per_msg': cpu,
        'read': read,
        'play': play,
        'ratios': {
            'written_ratio': min(r['written_ratio'] for rs in runs.values() for r in rs),
            'recorder_cpu_single_over_events': cpu['single'] / cpu['events'],
            'play_wall_over_bag': play['wall_over_bag_duration'],
        },
        'medians': {
            'write_per_msg_us': writer['write_per_msg']['p50_us'],
            'play_lateness_us': play['lateness']['p50_us'],
        },
        'p99s': {
            'write_per_msg_us': writer['write_per_msg']['p99_us'],
            'play_lateness_us': play['lateness']['p99_us'],
        },
    }
    emit('bag_record', result, args.json)


if __name__ == '__main__':
    main()
