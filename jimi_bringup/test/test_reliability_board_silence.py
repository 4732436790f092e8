"""Fault tolerance: a motor board stops sending for 200 ms, then returns.

The real motor_board_driver runs as its own process (over DDS, private domain) against two
emulated boards of jimi_driver (in this process, on free loopback ports). This process arms the
driver and publishes a duty command to both actuators; then the hip board's `silent` fault
is set for 200 ms. Asserted: the driver flags the hip link (diagnostics ERROR 'silent for',
a COMMS fault, silences = 1), the hip board applies zero duty during the gap (no command
reaches it: its own watchdog trips), the session recovers (the same session, states flowing,
duty applied again), and the knee keeps running throughout (states, commands, duty).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
import subprocess
import sys
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import qos_profile_sensor_data
from std_srvs.srv import SetBool
import yaml

from jimi_bringup.cli.testing import stop, wait_until
from jimi_hardware import protocol as proto
from jimi_hardware.board_emulator_core import DcMotorPhysics, EmulatedBoard, MotorSample
from jimi_msgs.msg import ActuatorCommand, ActuatorState  # type: ignore[attr-defined]

BOARDS = Path(__file__).resolve().parents[2] / 'jimi_hardware' / 'config' / 'boards_sim.yaml'
DUTY = 0.02  # [-] |commanded PWM duty|, sign alternating at 1 Hz (the joint stays near zero)
SILENCE = 0.2  # [s]


@dataclass
class RecordingPhysics(DcMotorPhysics):
    """DcMotorPhysics that logs (monotonic time [s], applied duty [-]) of every board step."""

    log: list[tuple[float, float]] = field(default_factory=list)

    def step(self, dt: float, duty: float) -> MotorSample:
        self.log.append((time.monotonic(), duty))
        return super().step(dt, duty)


def driven(duty: float) -> bool:
    """The board applied the commanded duty (either sign), not its watchdog's zero.

    Across a sign change the step sees the mean of the two duties over its period (a board
    applies a command on receipt), so anything non-zero within the commanded magnitude.
    """
    return duty != 0.0 and abs(duty) <= DUTY + 1e-9


def window(log: list[tuple[float, float]], t0: float, t1: float) -> list[float]:
    return [d for t, d in list(log) if t0 <= t <= t1]


@pytest.mark.e2e
@pytest.mark.slow
@pytest.mark.timeout(180)
def test_board_silent_200ms_flagged_made_safe_recovered_other_board_unaffected(
    ros_env: dict[str, str], tmp_path: Path
) -> None:
    physics = {'hip': RecordingPhysics(), 'knee': RecordingPhysics()}
    boards = {
        'hip': EmulatedBoard(1, physics=physics['hip']).start(),
        'knee': EmulatedBoard(2, physics=physics['knee']).start(),
    }
    raw = yaml.safe_load(BOARDS.read_text())
    for name, board in boards.items():
        raw['boards'][name]['port'] = board.address[1]
    (tmp_path / 'boards.yaml').write_text(yaml.safe_dump(raw))
    log = tmp_path / 'driver.log'
    with log.open('wb') as out:
        driver = subprocess.Popen(
            [sys.executable, '-m', 'jimi_driver.motor_board_driver', '--ros-args',
             '-p', f'boards_file:={tmp_path / "boards.yaml"}', '-p', 'host_address:=127.0.0.1',
             '-p', 'host_port:=0', '-p', 'allow_uncalibrated:=true',
             '-p', 'configure_timeout:=60.0', '-p', 'diagnostics_period:=0.1',
             '-p', 'resession_timeout:=5.0',  # a loaded machine stalls processes for > 1 s
             '-p', f'calibration_file:={tmp_path / "cal.yaml"}'],
            env=ros_env, stdout=out, stderr=subprocess.STDOUT,
        )  # fmt: skip
    context = rclpy.context.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('silence_probe', context=context)
    lock = threading.Lock()
    states: dict[str, list[float]] = {'hip': [], 'knee': []}  # arrival monotonic [s]
    diags: list[tuple[float, dict[str, tuple[int, str, dict[str, str]]]]] = []

    def on_state(msg: ActuatorState) -> None:
        with lock:
            states[msg.name].append(time.monotonic())

    def on_diag(msg: DiagnosticArray) -> None:
        entry = {}
        for s in msg.status:
            name = s.name.split(': ')[-1]
            if name in states:
                values = {kv.key: kv.value for kv in s.values}
                entry[name] = (int.from_bytes(s.level, 'little'), s.message, values)
        if entry:
            with lock:
                diags.append((time.monotonic(), entry))

    for name in states:
        node.create_subscription(
            ActuatorState, f'actuators/{name}/state', on_state, qos_profile_sensor_data
        )
    node.create_subscription(DiagnosticArray, 'diagnostics', on_diag, 50)
    pubs = {
        n: node.create_publisher(
            ActuatorCommand, f'actuators/{n}/command', qos_profile_sensor_data
        )
        for n in states
    }
    arm = node.create_client(SetBool, 'motor_board_driver/arm')
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    threading.Thread(target=executor.spin, daemon=True).start()
    done = threading.Event()

    def command_loop() -> None:  # ~500 Hz per actuator
        while not done.is_set():
            duty = DUTY if int(time.monotonic() * 2) % 2 else -DUTY
            for n, pub in pubs.items():
                pub.publish(ActuatorCommand(name=n, mode=ActuatorCommand.MODE_DUTY, setpoint=duty))
            time.sleep(0.002)

    commander = threading.Thread(target=command_loop, daemon=True)
    try:
        assert arm.wait_for_service(timeout_sec=90.0), log.read_text()[-3000:]
        future = arm.call_async(SetBool.Request(data=True))
        assert wait_until(future.done, 30.0) and future.result().success, future.result()
        commander.start()
        # Both boards streaming and driven before the fault.
        assert wait_until(
            lambda: all(any(driven(d) for d in window(p.log, time.monotonic() - 0.2,
                                                                  time.monotonic()))
                        for p in physics.values()),
            60.0,
        ), log.read_text()[-3000:]  # fmt: skip
        sessions_before = {n: b.counters.sessions_opened for n, b in boards.items()}
        knee_commands_before = len(boards['knee'].received(proto.Command))
        time.sleep(0.5)
        t0 = time.monotonic()
        boards['hip'].faults.silent = True
        time.sleep(SILENCE)
        boards['hip'].faults.silent = False
        t1 = time.monotonic()
        # Recovery: the hip is driven again and its states flow.
        assert wait_until(
            lambda: any(driven(d) for d in window(physics['hip'].log, t1, 1e9)), 30.0
        )
        assert wait_until(lambda: any(t > t1 for t in states['hip']), 30.0)
        time.sleep(1.0)  # diagnostics after the recovery (period 0.1 s)
        t_end = time.monotonic()
    finally:
        done.set()
        code = stop(driver, timeout=30.0)
        executor.shutdown(timeout_sec=2.0)
        node.destroy_node()
        rclpy.shutdown(context=context)
        for board in boards.values():
            board.stop()
    assert code == 0, log.read_text()[-3000:]
    with lock:
        hip_states, knee_states, reports = list(states['hip']), list(states['knee']), list(diags)
    # Flagged: the driver counted exactly one silence of the hip link (its silence_timeout
    # flag), and its reports during or after the gap show it: ERROR 'silent for ...' while a
    # report fell inside the gap (not guaranteed on a loaded machine: 0.1 s period), else the
    # COMMS fault or the board's COMMAND_TIMEOUT as the hip's last fault.
    last_hip = [r['hip'] for _, r in reports if 'hip' in r][-1]
    # (a loaded machine can stall a process past silence_timeout too: count, not equality)
    before_gap = [r['hip'] for t, r in reports if t < t0 and 'hip' in r]
    silences_before = int(before_gap[-1][2]['silences']) if before_gap else 0
    assert int(last_hip[2]['silences']) > silences_before, (silences_before, last_hip)
    seen = [r['hip'] for t, r in reports if t0 < t and 'hip' in r]
    assert any(
        (level == 2 and msg.startswith('silent for'))
        or v['last_fault'].startswith(('COMMS: silent for', 'COMMAND_TIMEOUT'))
        for level, msg, v in seen
    ), seen[:3]
    # The last fault is the silence, or the board's own report, after the return, that its
    # watchdog zeroed the duty meanwhile (depends on whether that first STATUS was seen).
    last_fault = last_hip[2]['last_fault']
    assert last_fault.startswith(('COMMS', 'COMMAND_TIMEOUT')), last_fault
    assert last_hip[1] != 'no session' and last_hip[2]['session_open'] == 'True'
    assert not last_hip[1].startswith('silent'), last_hip  # recovered
    # Made safe: the hip board applied zero duty for the end of the gap (its watchdog; no
    # command from the driver reached it), then the commanded duty again after the return.
    # The watchdog counts from the last COMMAND the board processed: on a loaded machine the
    # board thread can drain commands queued before the silence a little late.
    last_cmd = max(
        [r.time for r in boards['hip'].received(proto.Command) if t0 <= r.time <= t1],
        default=t0,
    )
    late = last_cmd + raw['boards']['hip']['board_command_timeout_ms'] * 1e-3 + 0.02  # [s]
    assert late < t1 - 0.05, (last_cmd - t0, 'commands kept reaching the silent board')
    gap_duty = window(physics['hip'].log, late, t1)
    assert gap_duty and all(d == 0.0 for d in gap_duty), gap_duty[:10]
    # The same session came back (no re-open needed for 200 ms).
    assert boards['hip'].counters.sessions_opened == sessions_before['hip']
    # The knee kept running: states during the gap, commands, the commanded duty throughout.
    knee_in_gap = [t for t in knee_states if t0 < t < t1]
    assert len(knee_in_gap) >= 20, len(knee_in_gap)
    assert all(driven(d) for d in window(physics['knee'].log, t0, t1))
    assert boards['knee'].counters.sessions_opened == sessions_before['knee']
    assert len(boards['knee'].received(proto.Command)) > knee_commands_before
    knee_reports = [r['knee'] for t, r in reports if t0 < t < t_end and 'knee' in r]
    assert knee_reports and not any(m.startswith('silent') for _, m, _ in knee_reports)
    assert hip_states and max(hip_states) > t1
    silent_at = [
        t for t, r in reports if t0 < t and 'hip' in r and r['hip'][1].startswith('silent')
    ]
    first_flag = min(silent_at) if silent_at else float('nan')  # [s]
    back = min(t for t, d in physics['hip'].log if t > t1 and driven(d)) - t1  # [s]
    flag = first_flag - t0  # [s]
    print(
        f'figures: silence {1e3 * (t1 - t0):.0f} ms; first ERROR report {1e3 * flag:.0f} ms'
        f' after it began; {len(gap_duty)} hip board steps at zero duty; knee states in gap'
        f' {len(knee_in_gap)}; hip duty back {1e3 * back:.1f} ms after return'
    )
