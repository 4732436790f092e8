"""Packet-to-topic latency and CPU of motor_board_driver at 2 boards x 1 kHz (+ 1 kHz commands).

Three processes: emulated boards (jimi_hardware.board_emulator_core), the driver node
(jimi_driver.motor_board_driver), and this script, which subscribes to actuators/*/state and
publishes actuators/*/command at 1 kHz per board. The boards stamp STATUS with their clock =
time.monotonic() (system-wide on Linux), so latency = monotonic() at the subscriber - board
time: UDP send -> driver receive -> decode/safety/command -> publish -> DDS -> rclpy callback.
The driver's own view (receipt -> publish returned) is read from its diagnostics.

    python bench/driver_latency.py [--duration 20] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import random
import socket
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from common import cpu_seconds

ROOT = Path(__file__).resolve().parent.parent
CONFIG = ROOT / 'jimi_hardware' / 'config' / 'boards_sim.yaml'


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(('127.0.0.1', 0))
        return int(sock.getsockname()[1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--duration', type=float, default=20.0, help='measured window [s]')
    parser.add_argument('--warmup', type=float, default=4.0, help='[s]')
    parser.add_argument('--json', action='store_true', help='print one JSON object')
    parser.add_argument('--no-commands', action='store_true', help='do not publish commands')
    parser.add_argument(
        '--rt',
        type=int,
        default=0,
        help='driver realtime_priority; the emulated boards and this probe run at rt - 5 / - 10',
    )
    args = parser.parse_args()

    env = dict(os.environ)
    env.setdefault('ROS_DOMAIN_ID', str(random.randint(150, 200)))

    def realtime(priority: int) -> None:
        if args.rt > 0:  # emulated hardware and the probe must not be the bottleneck
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))

    realtime(max(1, args.rt - 10))  # this process: inherited by the probe's threads
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    os.environ.update(env)
    from diagnostic_msgs.msg import DiagnosticArray
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import qos_profile_sensor_data
    from std_srvs.srv import SetBool
    import yaml

    from jimi_msgs.msg import ActuatorCommand, ActuatorState  # type: ignore[attr-defined]

    tmp = Path(tempfile.mkdtemp(prefix='driver_bench_'))
    ports = {'hip': free_port(), 'knee': free_port()}
    raw = yaml.safe_load(CONFIG.read_text())
    for name, port in ports.items():
        raw['boards'][name]['port'] = port
    (tmp / 'boards.yaml').write_text(yaml.safe_dump(raw))
    driver = subprocess.Popen(
        [sys.executable, '-m', 'jimi_driver.motor_board_driver', '--ros-args',
         '-p', f'boards_file:={tmp / "boards.yaml"}', '-p', 'host_address:=127.0.0.1',
         '-p', 'host_port:=0', '-p', 'allow_uncalibrated:=true', '-p', 'configure_timeout:=30.0',
         '-p', 'command_timeout:=0.1', '-p', 'diagnostics_period:=0.5',
         '-p', f'realtime_priority:={args.rt}',
         '-p', f'calibration_file:={tmp / "cal.yaml"}'],
        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    boards = subprocess.Popen(
        [sys.executable, '-m', 'jimi_hardware.board_emulator_core',
         '--board', f'1:{ports["hip"]}', '--board', f'2:{ports["knee"]}',
         '--duration', str(args.warmup + args.duration + 30.0), '--json-out', str(tmp / 'b.json')],
        env=env, preexec_fn=lambda: realtime(max(1, args.rt - 5)),
    )  # fmt: skip
    context = rclpy.context.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('driver_bench', context=context)
    latencies: dict[str, list[float]] = {'hip': [], 'knee': []}
    recording = threading.Event()
    diag: dict[str, DiagnosticArray] = {}

    def on_state(msg: ActuatorState) -> None:
        if recording.is_set():
            latencies[msg.name].append(time.monotonic() - msg.board_time)

    for name in latencies:
        node.create_subscription(
            ActuatorState, f'actuators/{name}/state', on_state, qos_profile_sensor_data
        )
    node.create_subscription(DiagnosticArray, 'diagnostics', lambda m: diag.update(d=m), 10)
    pubs = {
        n: node.create_publisher(
            ActuatorCommand, f'actuators/{n}/command', qos_profile_sensor_data
        )
        for n in latencies
    }
    arm = node.create_client(SetBool, 'motor_board_driver/arm')
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    threading.Thread(target=executor.spin, daemon=True).start()
    stop = threading.Event()
    sent_commands = [0]

    def command_loop() -> None:  # 1 kHz per board, small alternating duty
        period, next_t = 1e-3, time.monotonic()
        while not stop.is_set():
            setpoint = 0.02 if int(time.monotonic() * 2) % 2 else -0.02
            for name, pub in pubs.items():
                pub.publish(ActuatorCommand(name=name, mode=ActuatorCommand.MODE_DUTY,
                                            setpoint=setpoint))  # fmt: skip
                sent_commands[0] += 1
            next_t += period
            time.sleep(max(0.0, next_t - time.monotonic()))

    try:
        if not arm.wait_for_service(timeout_sec=60.0):
            raise SystemExit('driver did not come up (no ~/arm service within 60 s)')
        future = arm.call_async(SetBool.Request(data=True))
        end = time.monotonic() + 10.0
        while not future.done() and time.monotonic() < end:
            time.sleep(0.01)
        if not args.no_commands:
            threading.Thread(target=command_loop, daemon=True).start()
        time.sleep(args.warmup)
        cpu0, t0, cmd0 = cpu_seconds(driver.pid), time.monotonic(), sent_commands[0]
        recording.set()
        time.sleep(args.duration)
        recording.clear()
        cpu1, t1, cmd1 = cpu_seconds(driver.pid), time.monotonic(), sent_commands[0]
        time.sleep(1.0)
        report = diag.get('d')
    finally:
        stop.set()
        driver.terminate()
        boards.terminate()
        for proc in (driver, boards):
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
        executor.shutdown(timeout_sec=2.0)
        node.destroy_node()
        rclpy.shutdown(context=context)
    window = t1 - t0
    all_lat = np.array(latencies['hip'] + latencies['knee'] or [np.nan]) * 1e6
    result: dict[str, float | str] = {
        'machine': f'{os.cpu_count()} cores, shared with other sessions (loaded)',
        'duration_s': round(window, 2),
        'e2e_latency_p50_us': float(np.percentile(all_lat, 50)),
        'e2e_latency_p99_us': float(np.percentile(all_lat, 99)),
        'e2e_latency_max_us': float(all_lat.max()),
        'received_rate_hz_per_board': len(all_lat) / window / 2,
        'commands_published_hz_per_board': (cmd1 - cmd0) / window / 2,
        'driver_cpu_cores': (cpu1 - cpu0) / window,
        'load_average_1min': os.getloadavg()[0],
        'realtime_priority': float(args.rt),
    }
    if report is not None:
        for status in report.status:
            values = {kv.key: kv.value for kv in status.values}
            name = status.name.split(': ')[-1]
            if name in ('hip', 'knee'):
                result[f'{name}_driver_latency_p50_us'] = float(values['latency_p50_us'])
                result[f'{name}_driver_latency_p99_us'] = float(values['latency_p99_us'])
                result[f'{name}_loss_percent'] = float(values['loss_percent'])
    if args.json:
        print(json.dumps(result))
        return
    print(f'motor_board_driver, 2 boards x 1 kHz + commands 1 kHz, {window:.1f} s window')
    print(f'{"metric":40s} {"value":>12s}')
    for key, value in result.items():
        text = f'{value:12.3f}' if isinstance(value, float) else f'{value!s:>12s}'
        print(f'{key:40s} {text}')


if __name__ == '__main__':
    main()
