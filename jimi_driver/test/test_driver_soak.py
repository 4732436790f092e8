"""60 s soak: two emulated boards at 1 kHz -> motor_board_driver process -> topics.

Processes: the boards (jimi_hardware.board_emulator_core main), the driver
(jimi_driver.motor_board_driver main), and this test as the subscriber. Asserted: zero loss on
the loopback link, every status the boards sent published once or counted (superseded after a
host stall, or before activate), the subscriber saw them, and the rate is the boards' rate.
"""

from functools import partial
import json
import os
from pathlib import Path
import socket
import subprocess
import sys
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
import yaml

from jimi_hardware.board_config import default_path
from jimi_msgs.msg import ActuatorState  # type: ignore[attr-defined]

CONFIG = default_path('boards_sim.yaml')
DURATION = 60.0  # [s]


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(('127.0.0.1', 0))
        return int(sock.getsockname()[1])


def _realtime(priority: int):
    def apply() -> None:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        except PermissionError:
            pass  # not root: the test still runs, the rate may sag on a loaded machine

    return apply


@pytest.mark.slow
@pytest.mark.e2e
def test_two_boards_at_1khz_for_60_s_zero_loss(ros_env: dict[str, str], tmp_path: Path):
    ports = {'hip': free_udp_port(), 'knee': free_udp_port()}
    raw = yaml.safe_load(CONFIG.read_text())
    for name, port in ports.items():
        raw['boards'][name]['port'] = port
    boards_file = tmp_path / 'boards.yaml'
    boards_file.write_text(yaml.safe_dump(raw))
    counters_file = tmp_path / 'boards.json'

    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=int(ros_env['ROS_DOMAIN_ID']))
    probe = rclpy.create_node('soak_probe', context=context)
    counts = {'hip': 0, 'knee': 0}
    last: dict[str, DiagnosticArray] = {}

    def on_state(name: str, _raw: bytes) -> None:
        counts[name] += 1

    # best effort like the publisher, but a deep reader history: a Python subscriber on a
    # loaded machine takes messages in bursts; raw (CDR bytes, not converted to a message):
    # converting 2 kHz of ActuatorState took this probe more than a slow 2-core VM has
    deep = QoSProfile(
        depth=5000, reliability=ReliabilityPolicy.BEST_EFFORT, history=HistoryPolicy.KEEP_LAST
    )
    for name in counts:
        probe.create_subscription(
            ActuatorState, f'actuators/{name}/state', partial(on_state, name), deep, raw=True
        )
    probe.create_subscription(
        DiagnosticArray, 'diagnostics', lambda m: last.__setitem__('diag', m), 10
    )
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(probe)

    def spin() -> None:
        try:  # the subscriber must keep up with 2 kHz as well
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(10))
        except PermissionError:
            pass
        executor.spin()

    spinner = threading.Thread(target=spin, daemon=True)
    spinner.start()

    driver = subprocess.Popen(
        [sys.executable, '-m', 'jimi_driver.motor_board_driver', '--ros-args',
         '-p', f'boards_file:={boards_file}', '-p', 'host_address:=127.0.0.1',
         '-p', 'host_port:=0', '-p', 'configure_timeout:=20.0',
         '-p', 'diagnostics_period:=0.5', '-p', f'calibration_file:={tmp_path / "cal.yaml"}',
         # a hardware driver's I/O thread runs at real-time priority: on a shared 2-core
         # machine at load ~10 a normally scheduled Python thread falls behind 2 kHz
         '-p', 'realtime_priority:=20'],
        env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )  # fmt: skip
    boards = subprocess.Popen(
        [sys.executable, '-m', 'jimi_hardware.board_emulator_core',
         '--board', f'1:{ports["hip"]}', '--board', f'2:{ports["knee"]}',
         '--duration', str(DURATION), '--json-out', str(counters_file)],
        env=ros_env, preexec_fn=_realtime(15),  # emulated hardware keeps its 1 kHz clock
        stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        _, board_errors = boards.communicate(timeout=DURATION + 60)
        assert boards.returncode == 0, board_errors
        sent = json.loads(counters_file.read_text())

        def received_counts() -> tuple[str, ...]:
            return tuple(
                kv.value
                for s in last['diag'].status
                for kv in s.values
                if kv.key in ('received', 'published')
            )

        # let the driver drain what is still queued on a loaded machine (stable counts)
        previous: tuple[str, ...] = ()
        for _ in range(60):
            time.sleep(1.1)
            if received_counts() == previous:
                break
            previous = received_counts()
        diag = last['diag']
    finally:
        driver.terminate()
        try:
            output, _ = driver.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            driver.kill()
            output, _ = driver.communicate()
        executor.shutdown(timeout_sec=2.0)
        probe.destroy_node()
        rclpy.shutdown(context=context)
    for name, board_id in (('hip', '1'), ('knee', '2')):
        status = next(s for s in diag.status if s.name.endswith(f': {name}'))
        values = {kv.key: kv.value for kv in status.values}
        board_sent = sent[board_id]['status_sent']
        assert board_sent > 0.8 * 1000 * DURATION, f'{name}: {sent} {values} {board_errors}'
        print(name, values, sent[board_id])
        assert int(values['lost']) == 0 and int(values['sequence_gaps']) == 0, values
        assert int(values['received']) == board_sent, (values, sent[board_id])
        published = int(values['published'])
        # every status published once, except those that arrived before activate and those
        # skipped after a host stall of > 5 ms (the driver acts on the newest): all counted
        # How many is a speed figure of the machine (0.25-7.6 % on the slower 2-core VM, where
        # the driver process, this probe and the boards share 2 cores; bench/driver_latency.py
        # measures the driver): here only that each is counted, and a sanity bound.
        superseded = int(values.get('dropped: superseded (host behind)', '0'))
        assert superseded < 0.25 * board_sent, values
        assert published + int(values['received_while_inactive']) + superseded == board_sent, (
            values
        )
        assert published + superseded > board_sent - 2000  # configure took < 1 s of the 60
        # The subscriber side is best-effort DDS into this Python probe, sharing the 2 cores
        # with the driver and the boards: it took 79-100 % of what the driver published on the
        # slower VM (the driver's own counts above are the contract; this shows delivery).
        assert counts[name] >= 0.5 * published, (name, counts[name], published)
        # one answer to each status it handled (a superseded one is answered by the newer)
        assert sent[board_id]['commands_received'] >= 0.99 * (board_sent - superseded)
    assert 'sessions open' in output
    socket_status = next(s for s in diag.status if s.name.endswith(': socket'))
    io_thread = {kv.key: kv.value for kv in socket_status.values}['io_thread']
    assert io_thread.startswith(('SCHED_FIFO 20', 'normal (SCHED_FIFO 20 refused')), io_thread
