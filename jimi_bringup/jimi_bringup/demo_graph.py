"""The demo's DDS part: the whole graph, JIMI hopping, then recorded figures.

``jimi launch robot source:=sim arm:=true record:=true`` with the ideal-actuator overrides
(config/overrides/sim_ideal_actuators.yaml), or with ``actuators='hyposea'`` the simulated
HypoSEAs and their gait (config/overrides/hyposea_gait.yaml). With ``source='sim_udp'``
(``jimi demo``'s default) the HypoSEAs are behind emulated motor boards and a Vicon stream on
loopback UDP ports of the run's own (``board_emulator``), read by the real
``motor_board_driver`` and ``vicon_bridge``. Then ``hyposea_estimator``,
``robot_state_estimator`` (or the simulator's ground truth with ``state='ground_truth'``),
``centroidal_controller`` and ``hyposea_torque_controller`` close the loop over typed
messages (in the jimi_robot container, as ``jimi launch`` composes them by default). By
default the simulation keeps the wall clock, as the robot does; ``lockstep=True`` makes it
wait for the graph after every step (jimi_sim/lockstep.py), so the loop is the same on a
loaded machine, only slower than real time. After ``forward_after_hops`` hops a `cmd_vel` of
``forward_speed`` [m/s] is published (a node of this process watching controller/status).
Figures come from the recorded bag afterwards.
"""

from __future__ import annotations

from dataclasses import dataclass
import itertools
import json
import os
from pathlib import Path
import re
import signal
import subprocess
import sys
import threading
import time
from typing import Any

import numpy as np

from jimi_bringup.launching.resolve import CONTAINER_MODULE

STATES = ('estimated', 'ground_truth')
ACTUATORS = ('ideal', 'hyposea')
SOURCES = ('sim', 'sim_udp')
SIMULATION_NODE = {'sim': 'simulator', 'sim_udp': 'board_emulator'}  # publishes ground truth
OVERRIDES = {  # config/overrides/ file of each choice of the simulator's joints
    'ideal': 'sim_ideal_actuators.yaml',  # torque sources (the default)
    'hyposea': 'hyposea_gait.yaml',  # simulated HypoSEAs with the gait inside their envelope
}


@dataclass(frozen=True)
class GraphRun:
    """How to run the DDS part: wall seconds, state source, forward command."""

    seconds: float = 45.0  # wall time from the armed robot's release to Ctrl-C [s]
    state: str = 'ground_truth'  # or 'estimated' (robot_state_estimator in the loop)
    actuators: str = 'ideal'  # or 'hyposea' (the simulated HypoSEAs and their gait)
    source: str = 'sim'  # or 'sim_udp' (HypoSEA boards behind the real driver, over UDP)
    forward_speed: float = 0.5  # cmd_vel linear.x after the in-place hops [m/s]
    forward_after_hops: int = 8
    simulator_parameters: tuple[tuple[str, Any], ...] = ()  # e.g. (('status_loss', 0.2),)
    rss_warmup: float = 30.0  # resident memory is compared from this wall time on [s]
    lockstep: bool = False  # True: the simulation waits for the graph after every step
    until_hops: int = 0  # stop as soon as the controller reports this many hops (0: never)
    realtime: bool = True  # launch's realtime:= (SCHED_FIFO for the devices and the graph)

    def __post_init__(self) -> None:
        if self.state not in STATES:
            raise ValueError(f'graph state {self.state!r}; allowed: {list(STATES)}')
        if self.actuators not in ACTUATORS:
            raise ValueError(f'graph actuators {self.actuators!r}; allowed: {list(ACTUATORS)}')
        if self.source not in SOURCES:
            raise ValueError(f'graph source {self.source!r}; allowed: {list(SOURCES)}')
        if self.source == 'sim_udp' and (self.actuators, self.state) != ('hyposea', 'estimated'):
            raise ValueError(
                f'graph source sim_udp with actuators {self.actuators!r}, state {self.state!r}: '
                'the emulated boards are HypoSEAs and publish no robot_state (allowed: '
                "actuators 'hyposea', state 'estimated')"
            )
        if not 5.0 <= self.seconds <= 600.0:
            raise ValueError(f'graph seconds = {self.seconds}: allowed [5, 600] s')
        if self.until_hops < 0:
            raise ValueError(f'graph until_hops = {self.until_hops}: allowed >= 0 (0 = never)')


class ForwardCommander:
    """Publishes cmd_vel once the controller reports `after_hops` hops (own rclpy context)."""

    def __init__(self, speed: float, after_hops: int) -> None:
        from geometry_msgs.msg import Twist
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        from jimi_common.executor import spin_executor
        from jimi_msgs.msg import ControllerStatus  # type: ignore[attr-defined]

        self.speed, self.after_hops = speed, after_hops
        self.sent_at_hop: int | None = None
        self.hops = 0  # the controller's latest hop count
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('demo_forward_commander', context=self.context)
        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self.pub = self.node.create_publisher(Twist, 'cmd_vel', reliable)
        self._twist = Twist
        self.node.create_subscription(ControllerStatus, 'controller/status', self._on, reliable)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(
            target=spin_executor, args=(self.executor, self.context), daemon=True
        )
        self.thread.start()

    def _on(self, msg: Any) -> None:
        self.hops = int(msg.hop_count)
        if self.sent_at_hop is None and msg.hop_count >= self.after_hops:
            twist = self._twist()
            twist.linear.x = float(self.speed)
            for _ in range(3):  # reliable QoS; repeated so a late-matched reader still gets it
                self.pub.publish(twist)
            self.sent_at_hop = int(msg.hop_count)

    def close(self) -> None:
        """Shut the private context down and join the spinner."""
        import rclpy

        rclpy.try_shutdown(context=self.context)
        self.thread.join(timeout=5.0)


def overrides_file(out: Path, run: GraphRun) -> Path:
    """The shipped overrides of run.actuators, plus run.simulator_parameters (written to out/).

    The controller's QP deadline: lifted in lockstep (the simulation waits for the controller,
    so a wall-clock deadline only discards good solutions on a loaded machine); in real time
    the controller's own (a late solution is not used), whatever the shipped file says.
    """
    import yaml

    from jimi_bringup.cli.ament import share_dir

    shipped = share_dir('jimi_bringup') / 'config' / 'overrides' / OVERRIDES[run.actuators]
    data = yaml.safe_load(shipped.read_text())
    controller = data['/**/centroidal_controller']['ros__parameters']
    if run.lockstep:
        controller['qp_time_limit'] = 0.1
    else:
        controller.pop('qp_time_limit', None)
    if run.simulator_parameters:
        section = f'/**/{SIMULATION_NODE[run.source]}'
        data.setdefault(section, {'ros__parameters': {}})
        data[section]['ros__parameters'].update(dict(run.simulator_parameters))
    if run.source == 'sim_udp':
        data.update(private_udp_ports(out)[1])
    path = out / 'overrides.yaml'
    path.write_text(yaml.safe_dump(data))
    return path


def free_udp_port() -> int:
    """A UDP port of loopback free now (the kernel's pick)."""
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(('127.0.0.1', 0))
        return int(sock.getsockname()[1])


def private_udp_ports(out: Path) -> tuple[Path, dict[str, Any]]:
    """A boards file in out/ with free loopback ports, and the overrides of the other ports.

    The board emulator, the driver and the bridge get ports of their own: DDS domains isolate
    topics, not sockets, so another sim_udp run on the machine must not cross-talk.
    """
    import yaml

    from jimi_bringup.cli.ament import share_dir

    boards = yaml.safe_load(
        (share_dir('jimi_hardware') / 'config' / 'boards_sim.yaml').read_text()
    )
    for entry in boards['boards'].values():
        entry['port'] = free_udp_port()
    boards_file = out / 'boards.yaml'
    boards_file.write_text(yaml.safe_dump(boards))
    vicon = free_udp_port()
    return boards_file, {
        '/**/board_emulator': {'ros__parameters': {'vicon_port': vicon}},
        '/**/vicon_bridge': {'ros__parameters': {'port': vicon}},
        '/**/motor_board_driver': {'ros__parameters': {'host_port': 0}},
    }


def launch_command(bag: Path, run: GraphRun, overrides: Path | None = None) -> list[str]:
    """The `jimi launch robot ...` command line of the DDS part."""
    overrides = overrides or overrides_file(bag.parent, run)
    source = [f'source:={run.source}']
    if run.source == 'sim_udp':  # the boards file overrides_file wrote beside its ports
        source += [
            f'boards_file:={bag.parent / "boards.yaml"}',
            f'calibration_file:={bag.parent / "calibration.yaml"}',
        ]
    else:
        source.append(f'ground_truth:={"true" if run.state == "ground_truth" else "false"}')
    return [
        sys.executable,
        '-m',
        'jimi_bringup.cli.main',
        'launch',
        'robot',
        *source,
        f'lockstep:={"true" if run.lockstep else "false"}',
        f'realtime:={"true" if run.realtime else "false"}',
        'arm:=true',
        'record:=true',
        f'bag:={bag}',
        f'overrides:={overrides}',
    ]


CLOCK_TICKS = os.sysconf('SC_CLK_TCK')  # /proc/<pid>/stat CPU times are in these [1/s]


def _program_name(args: list[str]) -> str:
    """'jimi bag record' for `python .../jimi bag record -o ...`: program and sub-commands.

    A container (`python -m jimi_bringup.launching.container SPEC`) is named as its spec says.
    """
    if CONTAINER_MODULE in args and args.index(CONTAINER_MODULE) + 1 < len(args):
        try:
            return str(json.loads(args[args.index(CONTAINER_MODULE) + 1])['name'])
        except (ValueError, KeyError, TypeError):
            return 'container'
    words = [a for a in args if not Path(a).name.startswith('python')]
    if not words:
        return ''
    program = [Path(words[0]).name]
    for word in words[1:3]:
        if word.startswith('-'):
            break
        program.append(word)
    return ' '.join(program)


def _processes(root: int) -> dict[str, tuple[int, float]]:
    """Resident memory [kB] and CPU time so far [s] of each descendant process of `root`.

    Keyed by ROS node name (`pid<N>` for a process that names none).
    """
    parents: dict[int, int] = {}
    for entry in Path('/proc').iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / 'stat').read_text()
                parents[int(entry.name)] = int(stat.rsplit(')', 1)[1].split()[1])
            except (OSError, ValueError, IndexError):
                continue  # exited meanwhile
    family: set[int] = set()
    frontier = {root}
    while frontier:
        frontier = {p for p, pp in parents.items() if pp in frontier} - family
        family |= frontier
    out: dict[str, tuple[int, float]] = {}
    for pid in family:
        try:
            args = (Path('/proc') / str(pid) / 'cmdline').read_bytes().split(b'\0')
            status = (Path('/proc') / str(pid) / 'status').read_text()
            fields = (Path('/proc') / str(pid) / 'stat').read_text().rsplit(')', 1)[1].split()
        except OSError:
            continue
        names = [a.decode()[len('__node:=') :] for a in args if a.startswith(b'__node:=')]
        names.append(_program_name([a.decode(errors='replace') for a in args if a]) or f'pid{pid}')
        rss = [int(line.split()[1]) for line in status.splitlines() if line.startswith('VmRSS')]
        cpu = (int(fields[11]) + int(fields[12])) / CLOCK_TICKS  # utime + stime
        if rss:
            out[names[0]] = (rss[0], cpu)
    return out


STARTUP_TIMEOUT = 120.0  # [s] wall: node start-up (Pinocchio imports) on a loaded machine
RUNNING = 'simulator/pause(False): running'  # arm_robot's line once the robot is released


def running_line(source: str) -> str:
    """arm_robot's log line once it has released the simulation of `source`."""
    return f'{SIMULATION_NODE[source]}/pause(False): running'


def _wait_until_running(
    log: Path, proc: subprocess.Popen[bytes], timeout: float, source: str = 'sim'
) -> bool:
    """Wait until arm_robot has armed the controller and released the simulation."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and proc.poll() is None:
        if running_line(source) in log.read_text(errors='replace'):
            return True
        time.sleep(0.5)
    return False


def run_graph(out: Path, run: GraphRun) -> dict[str, Any]:
    """Launch, wait for the armed robot, command forward, stop and summarize.

    The run stops run.seconds after the release, or once run.until_hops hops are reported.
    """
    bag, log = out / 'graph', out / 'graph_launch.log'
    cmd = launch_command(bag, run, overrides_file(out, run))
    commander = ForwardCommander(run.forward_speed, run.forward_after_hops)
    rss_first: dict[str, int] = {}
    rss_last: dict[str, int] = {}
    cpu_start: dict[str, float] = {}  # CPU time [s] of each process when the robot is released
    cpu_end: dict[str, float] = {}
    try:
        with log.open('w') as f:
            proc = subprocess.Popen(cmd, stdout=f, stderr=subprocess.STDOUT, env=dict(os.environ))
            started = _wait_until_running(log, proc, STARTUP_TIMEOUT, run.source)
            start = time.monotonic()
            cpu_start = {n: cpu for n, (_, cpu) in _processes(proc.pid).items()}
            while started and (elapsed := time.monotonic() - start) < run.seconds:
                if run.until_hops and commander.hops >= run.until_hops:
                    break
                time.sleep(min(1.0, max(run.seconds - elapsed, 0.0)))
                sample = _processes(proc.pid)
                cpu_end = {n: cpu for n, (_, cpu) in sample.items()}
                if time.monotonic() - start >= run.rss_warmup:
                    rss_last = {n: rss for n, (rss, _) in sample.items()}
                    rss_first = rss_first or rss_last
            ran_for = time.monotonic() - start  # wall time the robot ran [s]
            proc.send_signal(signal.SIGINT)
            try:
                code = proc.wait(timeout=60.0)
            except subprocess.TimeoutExpired:
                proc.kill()
                code = proc.wait()
    finally:
        commander.close()
    text = log.read_text(errors='replace')
    lost = re.findall(r'total: (\d+) written, (\d+) known lost', text)
    result: dict[str, Any] = {
        'command': ' '.join(cmd[2:]),
        'source': run.source,
        'state_source': run.state,
        'launch_exit_code': code,
        'robot_started': started,
        'forward_command_at_hop': commander.sent_at_hop,
        'forward_speed_command_m_s': run.forward_speed,
        'messages_known_lost': int(lost[-1][1]) if lost else None,
        'resident_memory_kb': {
            n: {'after_warmup': rss_first[n], 'end': rss_last[n]}
            | {'growth_percent': round(100.0 * (rss_last[n] / rss_first[n] - 1.0), 2)}
            for n in sorted(set(rss_first) & set(rss_last))
        },
    }
    if not bag.exists():
        return result | {'bag': None, 'error': f'no bag written; see {log}'}
    summary = summarize_bag(bag, commander.sent_at_hop, SIMULATION_NODE[run.source])
    if summary['real_time_factor'] is None and started and ran_for > 0.0:
        # the board emulator reports no achieved factor: sim time over the wall time it ran
        summary['real_time_factor'] = round(summary['sim_time_s'] / ran_for, 3)
    # lockstep: CPU per simulated second (what real time would need); real time: per wall
    # second of the released robot (the truth stamps also span the frozen start-up)
    per = summary['sim_time_s'] if run.lockstep else ran_for
    return result | summary | cpu_budget(cpu_start, cpu_end, per)


def cpu_budget(start: dict[str, float], end: dict[str, float], sim_time: float) -> dict[str, Any]:
    """CPU seconds each process spent per simulated second while the robot ran.

    In lockstep the graph runs as slowly as it must, so this is the CPU each node needs to keep
    up in real time; their sum is the number of cores a real-time run (sim_udp, hardware)
    would need on this machine.
    """
    if sim_time <= 0.0:
        return {}
    per = {n: round((end[n] - start[n]) / sim_time, 3) for n in sorted(set(start) & set(end))}
    return {'cpu_s_per_sim_s': per, 'cores_for_real_time': round(sum(per.values()), 2)}


def _read(bag: Path, topics: set[str]) -> dict[str, list[Any]]:
    from rosbags.highlevel import AnyReader

    found: dict[str, list[Any]] = {t: [] for t in topics}
    with AnyReader([bag]) as reader:  # the bag carries its message definitions
        conns = [c for c in reader.connections if c.topic in topics]
        for conn, _, raw in reader.messages(connections=conns):
            found[conn.topic].append(reader.deserialize(raw, conn.msgtype))
    return found


def _stamp(msg: Any) -> float:
    return float(msg.header.stamp.sec) + 1e-9 * float(msg.header.stamp.nanosec)


def apex_rises(truth: list[Any], events: list[Any]) -> list[float]:
    """CoM rise [m] from each lift-off to the apex before the next touch-down (ground truth)."""
    t = np.array([_stamp(m) for m in truth])
    z = np.array([m.com_z for m in truth])
    marks = sorted((_stamp(e), int(e.kind)) for e in events if int(e.kind) in (1, 2))
    rises = []
    for (t0, k0), (t1, k1) in itertools.pairwise(marks):
        if (k0, k1) != (2, 1):  # LIFTOFF then TOUCHDOWN
            continue
        window = (t >= t0) & (t <= t1)
        if window.sum() >= 2:
            rises.append(float(z[window].max() - z[window][0]))
    return rises


def occlusion_report(bag: Path, start: float, duration: float) -> dict[str, Any]:
    """Hopping and the state estimator's flags around a Vicon occlusion.

    The occlusion spans [start, start + duration] in sim time [s]. Reports the hops before it
    and at the end, and when robot_state said POSE_STALE.
    """
    msgs = _read(bag, {'/controller/status', '/robot_state'})
    status, states = msgs['/controller/status'], msgs['/robot_state']
    stale = [_stamp(m) for m in states if int(m.status_flags) & int(m.STATUS_POSE_STALE)]
    return {
        'occlusion_s': [start, start + duration],
        'hops_before_occlusion': max(
            (int(m.hop_count) for m in status if _stamp(m) < start), default=0
        ),
        'hops_at_end': int(status[-1].hop_count) if status else 0,
        'pose_stale_from_to_s': [round(min(stale), 3), round(max(stale), 3)] if stale else None,
        'max_pose_age_s': round(max((float(m.pose_age) for m in states), default=0.0), 3),
    }


ESTIMATOR_TOPICS = {  # summary key -> the topic whose rate it is
    'robot_state_rate_hz_sim': '/robot_state',
    'actuator_estimate_rate_hz_sim': '/actuators/hip/estimate',
}


def estimator_figures(
    topics: list[Any], diag: dict[str, dict[str, str]], sim_time: float
) -> dict[str, Any]:
    """The estimators' loop rates (messages per sim second) and rejected inputs.

    They run on their inputs' arrivals, not on a timer, so they have no overruns: what they
    could not use is counted as rejected (diagnostics of robot_state_estimator and of each
    hyposea_estimator actuator).
    """
    counts = {t.topic: t.count for t in topics}
    out: dict[str, Any] = {
        key: round(counts.get(topic, 0) / sim_time, 1) if sim_time > 0 else None
        for key, topic in ESTIMATOR_TOPICS.items()
    }
    rejected = int(diag.get('robot_state_estimator', {}).get('rejected_inputs', 0) or 0)
    for name, values in diag.items():
        if name.startswith('hyposea_estimator'):
            rejected += sum(int(values.get(k, 0) or 0) for k in REJECTED_KEYS)
    return out | {'estimator_rejected_inputs': rejected}


REJECTED_KEYS = ('rejected_nonfinite', 'rejected_backwards')  # hyposea_estimator diagnostics


def summarize_bag(
    bag: Path, forward_hop: int | None, truth_node: str = 'simulator'
) -> dict[str, Any]:
    """Hops, falls, apex, speeds, cone violations, loop figures and counts of the recorded run.

    truth_node: the node publishing ~/ground_truth (simulator, or board_emulator for sim_udp).
    """
    from jimi_bringup.bag.info import bag_info

    info = bag_info(bag)
    truth_topic = f'/{truth_node}/ground_truth/robot_state'
    events_topic = f'/{truth_node}/ground_truth/contact_events'
    msgs = _read(bag, {'/controller/status', truth_topic, events_topic, '/diagnostics'})
    status, truth = msgs['/controller/status'], msgs[truth_topic]
    events = msgs[events_topic]
    diag: dict[str, dict[str, str]] = {}
    factors = []  # the achieved real-time factor, one per second while the robot runs
    for array in msgs['/diagnostics']:
        for s in array.status:
            diag[s.name] = {kv.key: kv.value for kv in s.values}
            if s.name == 'simulator' and s.message == 'running':
                factors.append(float(diag[s.name].get('real_time_factor_achieved', 0.0)))
            elif s.name == truth_node and 'real_time_factor_achieved' in diag[s.name]:
                factors.append(float(diag[s.name]['real_time_factor_achieved']))  # free-running
    sim, ctrl = diag.get(truth_node, {}), diag.get('centroidal_controller: controller', {})
    last = status[-1] if status else None
    hops_at_forward = forward_hop or 0
    speeds = [float(m.forward_speed) for m in status if m.hop_count > hops_at_forward + 3]
    rises = apex_rises(truth, events)
    # the span of the stamps: sim time from 0 in lockstep, wall-clock times in real time
    sim_time = _stamp(truth[-1]) - _stamp(truth[0]) if truth else 0.0
    steps = int(ctrl.get('steps', 0) or 0)
    return {
        'bag': str(bag),
        'sim_time_s': round(sim_time, 3),
        'real_time_factor': round(float(np.median(factors)), 3) if factors else None,
        'hops': int(last.hop_count) if last else 0,
        'falls': int(sim.get('fallen') == 'True'),
        'controller_safety_state_at_end': int(last.safety_state) if last else None,
        'controller_safety_reason_at_end': str(last.safety_reason) if last else None,
        'mean_apex_height_m': round(float(np.mean(rises[3:])), 4) if rises[3:] else None,
        'mean_forward_speed_m_s': round(float(np.mean(speeds)), 3) if speeds else None,
        'friction_cone_violations': int(sum(1 for e in events if int(e.kind) == 3)),
        'control_steps': steps,
        'control_step_overruns': int(ctrl.get('step_overruns', 0) or 0),
        'qp_failures': int(ctrl.get('qp_failures', 0) or 0),
        'control_rate_hz_sim': round(steps / sim_time, 1) if sim_time > 0 else None,
        **estimator_figures(info.topics, diag, sim_time),
        'lockstep_timeouts': int(sim.get('lockstep_timeouts', 0) or 0),
        'lockstep_wait_mean_ms': round(1e3 * float(sim.get('lockstep_wait_mean_s', 'nan')), 3),
        'messages_recorded': info.message_count,
        'topics_recorded': len(info.topics),
    }
