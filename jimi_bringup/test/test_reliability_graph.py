"""Fault tolerance of the simulated graph over DDS (real processes under `jimi launch`).

(a) robot_state_estimator is SIGKILLed while JIMI hops on its state: `jimi launch robot
    source:=sim lockstep:=true arm:=true` (the demo's graph, ideal actuators), killed after
    the third hop. The controller enters SAFETY_STALE_STATE within 20 ms (its own clock, sim
    time) of the state going stale, the other processes keep running, the launcher respawns
    the estimator (estimation_control.launch.yaml: `respawn: 'true'`) and the controller
    can be re-armed. In
    lockstep the simulator stops waiting for the dead estimator after one `lockstep_timeout`
    (jimi_sim/lockstep.py), so sim time runs on and the state does go stale.
(c) every Vicon body is occluded for 300 ms (jimi_sim `vicon_occlusions`): robot_state keeps
    flowing, flagged STATUS_POSE_STALE during the gap, and recovers afterwards (at a reduced
    `real_time_factor` so that the 1 kHz nodes keep up on a loaded 2-core machine).

All assertions are in sim time, the nodes' own clock.
"""

from __future__ import annotations

from collections.abc import Iterator
import itertools
import os
from pathlib import Path
import re
import signal
import threading

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from std_srvs.srv import SetBool
import yaml

from jimi_bringup.cli.testing import start_jimi, stop, wait_until
from jimi_bringup.demo_graph import RUNNING
from jimi_msgs.msg import ControllerStatus, RobotState  # type: ignore[attr-defined]

CONFIG = Path(__file__).resolve().parent.parent / 'config'
STATE_TIMEOUT = 0.02  # [s] centroidal_controller state_timeout (its default)
STARTED = re.compile(r"started '([^']+)' \(pid (\d+)[,)]")


def stamp(msg: RobotState | ControllerStatus) -> float:
    """Header stamp [s]."""
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


def describe(path: Path, rtf: float, occlusions: list[str]) -> Path:
    """A small launch description: simulator and robot_state_estimator, no control."""

    def value(name: str, v: object) -> dict:
        return {'name': name, 'value': v}

    nodes: list[dict] = [
        {
            'node': {
                'pkg': 'jimi_sim',
                'exec': 'simulator',
                'name': 'simulator',
                'on_exit': 'shutdown',
                'param': [
                    {'from': str(CONFIG / 'simulator.yaml')},
                    value('use_sim_time', False),
                    value('actuators', 'ideal'),
                    value('initial_state', 'drop'),
                    value('real_time_factor', rtf),
                    value('vicon_occlusions', occlusions or ['']),
                ],
            }
        },
        {
            'node': {
                'pkg': 'jimi_estimator',
                'exec': 'robot_state_estimator',
                'name': 'robot_state_estimator',
                'param': [{'from': str(CONFIG / 'estimator.yaml')}, value('use_sim_time', True)],
            }
        },
    ]
    path.write_text('# fault injection\n' + yaml.safe_dump({'launch': nodes}))
    return path


def hopping_overrides(path: Path) -> Path:
    """The demo's ideal-actuator overrides, with a controller status every step (1 ms)."""
    data = yaml.safe_load((CONFIG / 'overrides' / 'sim_ideal_actuators.yaml').read_text())
    data['/**/centroidal_controller']['ros__parameters'].update(
        status_every=1, state_timeout=STATE_TIMEOUT
    )
    path.write_text(yaml.safe_dump(data))
    return path


class Probe:
    """Subscribes to robot_state and controller/status in a private context of this process."""

    def __init__(self) -> None:
        self.context = rclpy.context.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('reliability_probe', context=self.context)
        self.lock = threading.Lock()
        self.states: list[tuple[float, int]] = []  # (stamp [s], status_flags)
        # (stamp [s], safety_state, reason, stamp of the state that step judged [s])
        self.status: list[tuple[float, int, str, float]] = []
        self.hops = 0  # hop_count of the latest controller/status
        self.phase = ControllerStatus.PHASE_FLIGHT
        self.node.create_subscription(
            RobotState, 'robot_state', self._on_state, qos_profile_sensor_data
        )
        reliable = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self.node.create_subscription(
            ControllerStatus, 'controller/status', self._on_status, reliable
        )
        self.arm_client = self.node.create_client(SetBool, 'centroidal_controller/arm')
        self.pause_client = self.node.create_client(SetBool, 'simulator/pause')
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.thread.start()

    def _on_state(self, msg: RobotState) -> None:
        with self.lock:
            self.states.append((stamp(msg), int(msg.status_flags)))

    def _on_status(self, msg: ControllerStatus) -> None:
        with self.lock:
            judged = msg.state_stamp.sec + 1e-9 * msg.state_stamp.nanosec
            self.status.append((stamp(msg), int(msg.safety_state), msg.safety_reason, judged))
            self.hops, self.phase = int(msg.hop_count), int(msg.phase)

    def snapshot(self) -> tuple[list[tuple[float, int]], list[tuple[float, int, str, float]]]:
        with self.lock:
            return list(self.states), list(self.status)

    def call(self, client, data: bool, timeout: float = 30.0) -> SetBool.Response:
        assert client.wait_for_service(timeout_sec=60.0), client.srv_name
        future = client.call_async(SetBool.Request(data=data))
        assert wait_until(future.done, timeout)
        return future.result()

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=2.0)
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)
        self.thread.join(timeout=5.0)


@pytest.fixture
def probe(ros_domain_id: int) -> Iterator[Probe]:
    p = Probe()
    yield p
    p.close()


def pids(log: Path) -> dict[str, list[int]]:
    """Every 'started NAME (pid N)' line of the launcher's output, in order."""
    out: dict[str, list[int]] = {}
    for name, pid in STARTED.findall(log.read_text(errors='replace')):
        out.setdefault(name, []).append(int(pid))
    return out


def alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


@pytest.mark.e2e
@pytest.mark.slow
@pytest.mark.timeout(360)
def test_estimator_killed_mid_hop_controller_safe_within_20ms_respawned_and_rearmed(
    ros_env: dict[str, str], tmp_path: Path, probe: Probe
) -> None:
    overrides = hopping_overrides(tmp_path / 'overrides.yaml')
    # a process per node (compose:=false): the estimator alone is killed and respawned
    args = ['launch', 'robot', 'source:=sim', 'lockstep:=true', 'arm:=true', 'compose:=false',
            f'overrides:={overrides}', '--log-dir', str(tmp_path / 'logs')]  # fmt: skip
    log = tmp_path / 'launch.out'
    launch = start_jimi(args, ros_env, log)
    try:
        # arm_robot arms the controller and releases the simulator once every node is up.
        released = wait_until(lambda: RUNNING in log.read_text(errors='replace'), 150.0)
        assert released, log.read_text()[-3000:]
        # JIMI hops on robot_state_estimator's state before the fault.
        assert wait_until(lambda: probe.hops >= 3, 150.0), (probe.hops, log.read_text()[-2000:])
        hops_at_kill, phase_at_kill = probe.hops, probe.phase
        before = pids(log)
        victim = before['robot_state_estimator'][0]
        os.kill(victim, signal.SIGKILL)
        assert wait_until(lambda: len(pids(log).get('robot_state_estimator', [])) == 2, 60.0)
        respawned = pids(log)['robot_state_estimator'][1]
        # State from the respawned estimator reaches the controller again.
        n_states = len(probe.snapshot()[0])
        assert wait_until(lambda: len(probe.snapshot()[0]) > n_states + 100, 90.0)
        states, status = probe.snapshot()
        # The last state of the killed estimator: the last stamp before the gap of the kill.
        stamps = [t for t, _ in states]
        gaps = [(b - a, i) for i, (a, b) in enumerate(itertools.pairwise(stamps))]
        gap, i = max(gaps)
        assert gap > STATE_TIMEOUT, 'no state gap after the kill'
        last_state = stamps[i]
        stale = [s for s in status if s[1] == ControllerStatus.SAFETY_STALE_STATE]
        assert stale, status[-5:]
        first_stale = min(t for t, _, _, _ in stale if t > last_state)
        reason = next(r for t, _, r, _ in stale if t == first_stale)
        assert 'robot_state is' in reason and 'old' in reason, reason
        stale_at = last_state + STATE_TIMEOUT  # [s] sim time the state went stale
        prior = [s for t, s, _, _ in status if t < first_stale][-1]
        assert prior == ControllerStatus.SAFETY_ARMED, prior  # killed while armed
        assert first_stale >= stale_at - 1e-9
        assert first_stale - stale_at <= 0.020, (first_stale, stale_at)
        print(
            f'figures: killed at hop {hops_at_kill} ({"stance" if phase_at_kill else "flight"}),'
            f' state gap {gap * 1e3:.1f} ms sim, safe mode'
            f' {1e3 * (first_stale - stale_at):.1f} ms after stale'
            f' (state_timeout {STATE_TIMEOUT * 1e3:.0f} ms), reason {reason!r}'
        )
        # Never armed on a stale state. Until the controller has a state of the respawned
        # estimator, every step is STALE_STATE; from then on a step is ARMED only on a state
        # at most state_timeout old, or FALLEN when the robot tumbled meanwhile. (The
        # controller's DDS reader may discover the new estimator a few hundred ms of sim time
        # before the probe's best-effort one does: the gap is judged on what each step saw.)
        resumed = stamps[i + 1]
        in_gap = [(t, s, j) for t, s, _, j in status if stale_at + 0.020 < t < resumed]
        assert len(in_gap) > 20, (stale_at, resumed)
        first_fresh = next((t for t, _, j in in_gap if j > last_state), resumed)
        old = [(t, s) for t, s, _ in in_gap if t < first_fresh]
        assert old and all(s == ControllerStatus.SAFETY_STALE_STATE for _, s in old), old[-5:]
        armed = [(t, j) for t, s, j in in_gap if s == ControllerStatus.SAFETY_ARMED]
        assert all(j > last_state and t - j <= STATE_TIMEOUT + 1e-9 for t, j in armed), armed[:5]
        allowed = (
            ControllerStatus.SAFETY_STALE_STATE,
            ControllerStatus.SAFETY_FALLEN,
            ControllerStatus.SAFETY_ARMED,
        )
        bad = [(t, s) for t, s, _ in in_gap if s not in allowed]
        assert not bad, (bad[:5], stale_at, resumed)
        print(
            f'figures: the controller judged a new state {1e3 * (first_fresh - stale_at):.0f} ms'
            f' sim after the stale point, the probe {1e3 * (resumed - stale_at):.0f} ms after'
        )
        # Nothing else crashed: the same PIDs, alive; the launcher still runs.
        for name in ('simulator', 'hyposea_estimator', 'centroidal_controller',
                     'hyposea_torque_controller'):  # fmt: skip
            assert pids(log)[name] == before[name], name
            assert alive(before[name][0]), name
        assert launch.poll() is None
        assert alive(respawned) and not alive(victim)
        # Re-arm: accepted, and the controller leaves STALE_STATE.
        t_rearm = status[-1][0]
        assert probe.call(probe.arm_client, True).success
        assert wait_until(
            lambda: any(
                t > t_rearm and s != ControllerStatus.SAFETY_STALE_STATE
                for t, s, _, _ in probe.snapshot()[1]
            ),
            30.0,
        )
        after = [(s, r) for t, s, r, _ in probe.snapshot()[1] if t > t_rearm]
        # ARMED, or FALLEN when the robot, unpowered while the state was stale, has tumbled:
        # either way the re-arm was taken and the state is fresh again.
        ok = (ControllerStatus.SAFETY_ARMED, ControllerStatus.SAFETY_FALLEN)
        assert after[-1][0] in ok, after[-5:]
        print(f'figures: after re-arm: {after[-1]}')
    finally:
        code = stop(launch, signal.SIGINT, timeout=60.0)
    assert code == 0, log.read_text()[-3000:]


@pytest.mark.e2e
@pytest.mark.slow
@pytest.mark.timeout(240)
def test_all_vicon_bodies_occluded_300ms_state_degraded_then_recovers(
    ros_env: dict[str, str], tmp_path: Path, probe: Probe
) -> None:
    t0, t1 = 1.5, 1.8  # [s] sim time of the occlusion window (all three bodies)
    windows = [f'{body}:{t0}:{t1}' for body in ('body', 'thigh', 'shank')]
    desc = describe(tmp_path / 'occl.launch.yaml', rtf=0.2, occlusions=windows)
    log = tmp_path / 'launch.out'
    launch = start_jimi(['launch', str(desc), '--log-dir', str(tmp_path / 'logs')], ros_env, log)
    try:
        assert wait_until(lambda: any(t > t1 + 0.5 for t, _ in probe.snapshot()[0]), 150.0), (
            log.read_text()[-3000:]
        )
        states, _ = probe.snapshot()
        assert launch.poll() is None
    finally:
        code = stop(launch, signal.SIGINT, timeout=60.0)
    assert code == 0, log.read_text()[-3000:]
    # From 0.5 s of sim time on: before it the estimator may start ahead of the first Vicon
    # pose (stale until one arrives), which is not the occlusion's doing.
    settled = 0.5  # [s]
    flagged = [t for t, f in states if t > settled and f & RobotState.STATUS_POSE_STALE]
    during = [(t, f) for t, f in states if t0 + 0.05 < t < t1]
    assert len(during) > 50, 'robot_state stopped during the occlusion'
    assert all(f & RobotState.STATUS_POSE_STALE for _, f in during)
    # Degraded around the window (pose_timeout + Vicon latency after each edge). Away from
    # it a pose may still come late on a loaded machine (the flag is then right): those
    # stray flags are counted, and must stay rare.
    near = [t for t in flagged if t0 - 0.1 < t < t1 + 0.2]
    assert min(near) >= t0 - 1e-3 and max(near) <= t1 + 0.1, (min(near), max(near))
    outside = [f for t, f in states if settled < t < t0 or t1 + 0.1 < t]
    stray = [t for t in flagged if not t0 - 0.1 < t < t1 + 0.2]
    print(
        f'figures: {len(during)} robot_state in the window, flagged {min(near):.3f}'
        f'..{max(near):.3f} s sim for occlusion {t0}..{t1} s; {len(stray)} stray flags'
        f' of {len(outside)} states outside it {[round(t, 3) for t in stray[:5]]}'
    )
    assert [t for t in states if t[0] > t1 + 0.1], 'no state after the occlusion'
    assert len(stray) <= 0.01 * len(outside), stray[:10]
