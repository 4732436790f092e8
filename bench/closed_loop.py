"""Closed loop at 1 kHz over DDS: emulated boards -> driver -> estimator -> controllers -> boards.

    python bench/closed_loop.py [--seconds 8] [--rounds 2] [--json]

The graph (`jimi launch` of a generated description, wall clock, private ROS domain):

- two emulated motor boards of jimi_driver (board_emulator_core, DC-motor plant) in their own
  process (this script with --boards-out) on free loopback ports, 1 kHz STATUS each, every
  STATUS sent and COMMAND received logged and handed back at the end;
- motor_board_driver (armed, uncalibrated allowed, `command_push` as `jimi launch robot`),
  hyposea_estimator, centroidal_controller, hyposea_torque_controller: separate processes
  (`compose:=false`) or, as `jimi launch robot` runs them by default, one container process
  (`compose:=true`, jimi_bringup.launching: intra-process bus, one I/O loop, lanes);
  three layouts (MODES): `separate` (a process per node, normal scheduling), `composed` (the
  container under SCHED_FIFO 50, the boards 60, the simulator 40: `jimi launch robot`'s
  default, realtime:=true) and `composed_normal` (the container, normal scheduling);
- simulator (ground-truth `robot_state` at 1 kHz for the controller; its own actuator, joint,
  Vicon topics and driver services remapped under `sim/`, so it is only the state source);
  `--no-sim` leaves it out (the disarmed controller then publishes its safe torque without a
  state: the STATUS -> command path through the torque node is the same, one 1 kHz process
  less on the machine).

Latency, per STATUS packet S of each board (board clock = CLOCK_MONOTONIC, system-wide):

- `loop`: S sent by the board -> the ActuatorCommand answering it (hyposea_torque_controller
  copies ActuatorState.sequence into ActuatorCommand.status_sequence) received by a DDS
  subscriber of this process: board -> UDP -> driver -> DDS -> torque node -> DDS.
- `board_loop`: S sent -> the COMMAND packet naming S (protocol field status_sequence)
  received by the board: board to board. With `command_push` the driver sends each torque
  loop's answer on arrival, naming the STATUS it answers, so this is the whole loop: board ->
  UDP -> driver -> torque node -> driver -> UDP -> board.
- deadline misses: STATUS packets whose `board_loop` exceeds one period (1 ms), and STATUS
  packets no COMMAND ever named (a late or skipped answer).

Each mode is compared with bench/dds_pingpong.py's round trip, measured in the same run,
interleaved (pingpong, separate, composed, pingpong, separate, composed, ...): ratios of p50
and p99 over the ping-pong figures of the same run.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import random
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from typing import Any

import numpy as np
import yaml

sys.path.insert(0, os.path.dirname(__file__))
from common import emit, machine, summarize

from jimi_common import realtime as rt

ROOT = Path(__file__).resolve().parent.parent
CONFIG = ROOT / 'jimi_bringup' / 'config'
BOARDS = ROOT / 'jimi_hardware' / 'config' / 'boards_sim.yaml'
PERIOD = 1e-3  # [s] STATUS period of the boards (1 kHz)
NAMES = ('hip', 'knee')
# measured process layouts: (compose, realtime); `composed` is `jimi launch robot`'s default
MODES = {'separate': (False, False), 'composed': (True, True), 'composed_normal': (True, False)}


def description(tmp: Path, boards_file: Path, sim: bool) -> Path:
    """The launch description of the measured graph (argument compose)."""
    wall = {'use_sim_time': False}
    sim_remaps = {f'actuators/{n}/{k}': f'sim/actuators/{n}/{k}' for n in NAMES
                  for k in ('state', 'command')}  # fmt: skip
    sim_remaps.update(
        {f'vicon/{b}/pose': f'sim/vicon/{b}/pose' for b in ('body', 'thigh', 'shank')}
    )
    sim_remaps.update({'joint_states': 'sim/joint_states', 'motor_board_driver/arm': 'sim/arm',
                       'motor_board_driver/calibrate': 'sim/calibrate'})  # fmt: skip

    def priority(value: int) -> dict[str, Any]:  # the nodes after it, under realtime:=true
        return {'let': {'name': 'jimi_realtime_priority',
                        'value': f'$(if $(var realtime) {value} 0)'}}  # fmt: skip

    def param(values: dict[str, Any]) -> list[dict[str, Any]]:
        return [{'name': k, 'value': v} for k, v in values.items()]

    def node(pkg: str, exe: str, cfg: str, extra: dict[str, Any]) -> dict:
        return {'node': {'pkg': pkg, 'exec': exe, 'name': exe, 'on_exit': 'shutdown',
                         'param': [{'from': str(CONFIG / cfg)},
                                   *param({**wall, **extra})]}}  # fmt: skip

    simulator = {'node': {
        'pkg': 'jimi_sim', 'exec': 'simulator', 'name': 'simulator', 'on_exit': 'shutdown',
        'remap': [{'from': a, 'to': b} for a, b in sim_remaps.items()],
        'param': [{'from': str(CONFIG / 'simulator.yaml')},
                  *param({**wall, 'ground_truth_state': True, 'actuators': 'ideal',
                          'sensors': False})]}}  # fmt: skip
    core = [
        {'let': {'name': 'jimi_container', 'value': '$(if $(var compose) jimi_core)'}},
        priority(rt.GRAPH_PRIORITY),
        node('jimi_driver', 'motor_board_driver', 'driver.yaml',
             {'boards_file': str(boards_file), 'host_address': '127.0.0.1',
              'host_port': 0, 'allow_uncalibrated': True, 'configure_timeout': 60.0,
              'resession_timeout': 5.0, 'command_push': True,
              'calibration_file': str(tmp / 'calibration.yaml')}),
        node('jimi_estimator', 'hyposea_estimator', 'estimator.yaml', {}),
        node('jimi_control', 'centroidal_controller', 'controller.yaml', {}),
        node('jimi_control', 'hyposea_torque_controller', 'controller.yaml', {}),
    ]  # fmt: skip
    choice = [{'value': 'true'}, {'value': 'false'}]
    args = [{'arg': {'name': name, 'default': 'false', 'choice': choice}}
            for name in ('compose', 'realtime')]  # fmt: skip
    sim_part = [priority(rt.SIMULATOR_PRIORITY), simulator] if sim else []
    desc = {'launch': [*args, *sim_part, *core]}
    path = tmp / 'closed_loop.launch.yaml'
    path.write_text('# bench/closed_loop.py graph\n' + yaml.safe_dump(desc, sort_keys=False))
    return path


def measure_loop(
    compose: bool, realtime: bool, seconds: float, warmup: float, env: dict[str, str], sim: bool
) -> dict:
    """Bring the graph up, measure `seconds` of 1 kHz closed loop, stop it.

    realtime: the priorities of `jimi launch robot realtime:=true` (jimi_common.realtime):
    the boards at SCHED_FIFO 60, the graph at 50, the simulator at 40.
    """
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import qos_profile_sensor_data
    from std_srvs.srv import SetBool

    from jimi_bringup.cli.testing import start_jimi, stop
    from jimi_msgs.msg import ActuatorCommand  # type: ignore[attr-defined]

    tmp = Path(tempfile.mkdtemp(prefix='closed_loop_'))
    ports = {n: free_port() for n in NAMES}
    raw = yaml.safe_load(BOARDS.read_text())
    for name, port in ports.items():
        raw['boards'][name]['port'] = port
    boards_file = tmp / 'boards.yaml'
    boards_file.write_text(yaml.safe_dump(raw))
    dump = tmp / 'boards.json'
    boards = subprocess.Popen(
        [sys.executable, __file__, '--boards-out', str(dump),
         '--ports', ','.join(f'{n}:{p}' for n, p in ports.items())],
        env={**env, rt.ENV_PRIORITY: str(rt.DEVICE_PRIORITY if realtime else 0)},
    )  # fmt: skip
    desc = description(tmp, boards_file, sim)
    launch = start_jimi(
        [
            'launch',
            str(desc),
            f'compose:={str(compose).lower()}',
            f'realtime:={str(realtime).lower()}',
            '--log-dir',
            str(tmp / 'logs'),
        ],
        env,
        tmp / 'launch.out',
    )
    context = rclpy.context.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('closed_loop_bench', context=context)
    answers: dict[str, dict[int, float]] = {n: {} for n in NAMES}  # seq -> arrival [s]
    recording = threading.Event()

    def on_command(msg: Any) -> None:
        now = time.monotonic()
        if recording.is_set() and msg.status_sequence:
            answers[msg.name].setdefault(int(msg.status_sequence), now)

    for n in NAMES:
        node.create_subscription(
            ActuatorCommand, f'actuators/{n}/command', on_command, qos_profile_sensor_data
        )
    arm = node.create_client(SetBool, 'motor_board_driver/arm')
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    try:
        if not arm.wait_for_service(timeout_sec=120.0):
            raise RuntimeError(f'driver never came up: {(tmp / "launch.out").read_text()[-2000:]}')
        future = arm.call_async(SetBool.Request(data=True))
        end = time.monotonic() + 30.0
        while not future.done() and time.monotonic() < end:
            time.sleep(0.01)
        # Warm-up: until tagged answers flow for both actuators, then `warmup` s more.
        recording.set()
        end = time.monotonic() + 120.0
        while time.monotonic() < end and not all(answers[n] for n in NAMES):
            time.sleep(0.1)
        if not all(answers[n] for n in NAMES):
            raise RuntimeError(f'no answers: {(tmp / "launch.out").read_text()[-2000:]}')
        time.sleep(warmup)
        for n in NAMES:
            answers[n].clear()
        t0 = time.monotonic()
        time.sleep(seconds)
        t1 = time.monotonic()
        time.sleep(0.3)  # late answers of the window's last packets
        recording.clear()
        load = os.getloadavg()[0]
    finally:
        code = stop(launch, timeout=30.0)
        executor.shutdown(timeout_sec=2.0)
        node.destroy_node()
        rclpy.shutdown(context=context)
        boards.send_signal(signal.SIGINT)
        boards.wait(timeout=60)
    logs = json.loads(dump.read_text())
    loop: list[float] = []
    board_loop: list[float] = []
    sent = unanswered = late = 0
    for n in NAMES:
        status = [(q, t) for q, t in logs[n]['status'] if t0 <= t <= t1]  # (sequence, sent [s])
        by_seq: dict[int, float] = {}  # status named -> first COMMAND naming it, at the board
        for t, q in logs[n]['commands']:
            by_seq.setdefault(q, t)
        for seq, t_s in status:
            sent += 1
            t_ans = answers[n].get(seq)
            if t_ans is not None:
                loop.append(t_ans - t_s)
            t_board = by_seq.get(seq)
            if t_board is None:
                unanswered += 1
                continue
            board_loop.append(t_board - t_s)
            late += int(t_board - t_s > PERIOD)
    return {
        'loop': summarize(loop),
        'board_loop': summarize(board_loop),
        'status_sent': sent,
        'unanswered': unanswered,
        'over_1ms': late,
        'deadline_miss_percent': 100.0 * (late + unanswered) / max(sent, 1),
        'load_average_1min': load,
        'launch_exit': code,
    }


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(('127.0.0.1', 0))
        return int(sock.getsockname()[1])


def run_boards(out: Path, ports: str) -> None:
    """The emulated boards' process: run until SIGINT, then dump STATUS and COMMAND logs."""
    from jimi_hardware import protocol as proto
    from jimi_hardware.board_emulator_core import BoardFleet, DcMotorPhysics, EmulatedBoard

    physics = {'hip': DcMotorPhysics(joint_stop=-2.5, stop_side=-1),
               'knee': DcMotorPhysics(joint_stop=2.8, stop_side=1)}  # fmt: skip
    boards = {}
    for spec in ports.split(','):
        name, _, port = spec.partition(':')
        board_id = NAMES.index(name) + 1
        boards[name] = EmulatedBoard(board_id, bind=('127.0.0.1', int(port)),
                                     physics=physics[name], status_log=400_000)  # fmt: skip
    with BoardFleet(list(boards.values())):
        rt.enter_requested('boards', stream=sys.stderr)  # stdout: the JSON
        try:
            while True:
                time.sleep(0.5)
        except KeyboardInterrupt:
            pass
    logs = {
        name: {
            'status': [(s.sequence, s.board_time_us * 1e-6) for s in b.status_log()],
            'commands': [(r.time, r.packet.status_sequence) for r in b.received(proto.Command)],
        }
        for name, b in boards.items()
    }
    out.write_text(json.dumps(logs))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seconds', type=float, default=8.0, help='measured window per run [s]')
    parser.add_argument('--warmup', type=float, default=3.0, help='[s] after answers flow')
    parser.add_argument('--rounds', type=int, default=2, help='interleaved rounds')
    parser.add_argument('--json', action='store_true')
    parser.add_argument('--no-sim', action='store_true', help='no simulator (no robot_state)')
    parser.add_argument('--boards-out', default='', help=argparse.SUPPRESS)
    parser.add_argument('--ports', default='', help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.boards_out:
        run_boards(Path(args.boards_out), args.ports)
        return
    env = dict(os.environ)
    env.setdefault('ROS_DOMAIN_ID', str(random.randint(150, 200)))
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    os.environ.update(env)
    import dds_pingpong

    runs: dict[str, list[dict]] = {'pingpong': [], **{mode: [] for mode in MODES}}
    for _ in range(args.rounds):
        runs['pingpong'].append(dds_pingpong.measure(args.seconds))
        for mode, (compose, realtime) in MODES.items():
            run = measure_loop(compose, realtime, args.seconds, args.warmup, env, not args.no_sim)
            runs[mode].append(run)
    result: dict[str, Any] = {}
    ping50 = float(np.median([r['p50_us'] for r in runs['pingpong']]))
    ping99 = float(np.median([r['p99_us'] for r in runs['pingpong']]))
    result['pingpong_rtt'] = {'p50_us': ping50, 'p99_us': ping99,
                              'lost': sum(r['lost'] for r in runs['pingpong'])}  # fmt: skip
    for mode in MODES:
        rs = runs[mode]
        for key in ('loop', 'board_loop'):
            p50 = float(np.median([r[key]['p50_us'] for r in rs]))
            p99 = float(np.median([r[key]['p99_us'] for r in rs]))
            entry = {'p50_us': p50, 'p99_us': p99}
            entry |= {'p50_over_pingpong': p50 / ping50, 'p99_over_pingpong': p99 / ping99}
            result[f'{mode}_{key}'] = entry
        result[f'{mode}_deadlines'] = {
            'status_sent': sum(r['status_sent'] for r in rs),
            'over_1ms': sum(r['over_1ms'] for r in rs),
            'unanswered': sum(r['unanswered'] for r in rs),
            'miss_percent': float(np.median([r['deadline_miss_percent'] for r in rs])),
        }
    result['simulator'] = not args.no_sim
    result['rounds'] = args.rounds
    result['seconds_per_run'] = args.seconds
    result['load_average_1min'] = float(
        np.median([r['load_average_1min'] for m in MODES for r in runs[m]])
    )
    result['machine'] = machine()
    emit('closed_loop', result, args.json)


if __name__ == '__main__':
    main()
