"""The demo's DDS part: JIMI hops over DDS (separate processes, lockstep), and its bag figures."""

import importlib.util
from pathlib import Path
import sys
from types import SimpleNamespace

import pytest

from jimi_bringup.demo_graph import (
    GraphRun,
    _processes,
    apex_rises,
    cpu_budget,
    launch_command,
)


def _stamped(t: float, **fields: float) -> SimpleNamespace:
    sec = int(t)
    stamp = SimpleNamespace(sec=sec, nanosec=round((t - sec) * 1e9))
    return SimpleNamespace(header=SimpleNamespace(stamp=stamp), **fields)


def test_apex_rises_are_measured_from_each_liftoff_to_the_next_touchdown() -> None:
    # A ballistic CoM: lift-off at 0.1 s with 1 m/s up, touch-down 0.2 s later: rise 5.1 cm.
    g, v0 = 9.81, 1.0
    truth = [_stamped(0.1 + k * 1e-3, com_z=0.7 + v0 * k * 1e-3 - 0.5 * g * (k * 1e-3) ** 2)
             for k in range(204)]  # fmt: skip
    events = [_stamped(0.05, kind=1), _stamped(0.1, kind=2), _stamped(0.3039, kind=1)]
    (rise,) = apex_rises(truth, events)
    assert rise == pytest.approx(v0**2 / (2 * g), abs=1e-5)
    assert apex_rises(truth, events[:2]) == []  # no touch-down after the lift-off yet


def test_cpu_budget_is_cpu_seconds_per_simulated_second_and_their_sum() -> None:
    start = {'simulator': 10.0, 'centroidal_controller': 5.0, 'gone': 1.0}
    end = {'simulator': 16.0, 'centroidal_controller': 9.5, 'new': 3.0}
    out = cpu_budget(start, end, sim_time=4.0)
    assert out['cpu_s_per_sim_s'] == {'centroidal_controller': 1.125, 'simulator': 1.5}
    assert out['cores_for_real_time'] == 2.62  # only processes seen at both ends count
    assert cpu_budget(start, end, sim_time=0.0) == {}


def test_processes_reports_each_child_by_node_name_with_growing_cpu_time() -> None:
    import subprocess
    import sys
    import time

    busy = 'import time\nt = time.process_time()\nwhile time.process_time() - t < 2.0: pass\n'
    grandchild = [sys.executable, '-c', busy, '--ros-args', '-r', '__node:=busy_node']
    launcher = f'import subprocess; subprocess.run({grandchild!r})'
    parent = subprocess.Popen([sys.executable, '-c', launcher])
    try:
        time.sleep(0.6)
        first = _processes(parent.pid)
        time.sleep(0.6)
        second = _processes(parent.pid)
    finally:
        parent.wait(timeout=20)
    assert 'busy_node' in first and 'busy_node' in second, (first, second)  # by __node:=
    rss, cpu = second['busy_node']
    assert rss > 1000  # [kB]: a Python interpreter
    assert cpu - first['busy_node'][1] > 0.2  # it burned CPU between the samples [s]


def test_unnamed_processes_are_named_by_their_program() -> None:
    from jimi_bringup.demo_graph import _program_name

    args = ['/venv/bin/python3.12', '/ws/lib/jimi_bringup/jimi', 'bag', 'record', '-o', 'x']
    assert _program_name(args) == 'jimi bag record'
    assert _program_name(['/usr/bin/python3', '/ws/lib/x/arm_robot', '--ros-args']) == 'arm_robot'
    assert _program_name([]) == ''


def test_graph_run_refuses_bad_settings_naming_them() -> None:
    with pytest.raises(ValueError, match="graph state 'truth'"):
        GraphRun(state='truth')
    with pytest.raises(ValueError, match='graph seconds = 1'):
        GraphRun(seconds=1)


def test_launch_command_is_the_sim_graph_with_the_shipped_overrides(tmp_path: Path) -> None:
    import yaml

    from jimi_bringup.cli.ament import share_dir

    shipped = yaml.safe_load(
        (share_dir('jimi_bringup') / 'config/overrides/sim_ideal_actuators.yaml').read_text()
    )
    for lockstep, deadline in ((False, None), (True, 0.1)):
        cmd = launch_command(tmp_path / 'bag', GraphRun(state='ground_truth', lockstep=lockstep))
        args = cmd[cmd.index('robot') + 1 :]
        assert {'source:=sim', 'arm:=true', 'ground_truth:=true'} <= set(args)
        overrides = Path(next(a for a in args if a.startswith('overrides:=')).split(':=', 1)[1])
        written = yaml.safe_load(overrides.read_text())
        controller = written['/**/centroidal_controller']['ros__parameters']
        # real time: the controller's own QP deadline; lockstep lifts it
        assert controller.pop('qp_time_limit', None) == deadline
        shipped['/**/centroidal_controller']['ros__parameters'].pop('qp_time_limit', None)
        assert written == shipped  # the rest as shipped


def test_hyposea_graph_runs_the_hyposea_gait_in_lockstep_without_a_qp_deadline(
    tmp_path: Path,
) -> None:
    import yaml

    from jimi_control.gains import SEA_GAINS

    run = GraphRun(
        actuators='hyposea', simulator_parameters=(('status_loss', 0.2),), lockstep=True
    )
    cmd = launch_command(tmp_path / 'bag', run)
    overrides = Path(next(a for a in cmd if a.startswith('overrides:=')).split(':=', 1)[1])
    data = yaml.safe_load(overrides.read_text())
    controller = data['/**/centroidal_controller']['ros__parameters']
    assert controller.pop('qp_time_limit') == 0.1
    assert controller == SEA_GAINS
    # the simulator keeps its default joints (hyposea); only the asked-for parameter changes
    assert data['/**/simulator']['ros__parameters'] == {'status_loss': 0.2}
    with pytest.raises(ValueError, match="graph actuators 'sea'"):
        GraphRun(actuators='sea')


@pytest.mark.e2e
@pytest.mark.slow
@pytest.mark.parametrize(
    ('state', 'seconds', 'forward_after', 'min_hops', 'min_apex'),
    [
        ('ground_truth', 45.0, 6, 10, 0.05),
        # jimi demo's default: robot_state_estimator in the loop, slower (~0.13x real time);
        # its 4-6 ms older state lands the apex short of the 10 cm command (5.5-7.3 cm seen)
        ('estimated', 60.0, 5, 9, 0.03),
    ],
)
def test_jimi_hops_over_dds_in_place_then_forward(
    ros_env: dict[str, str],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    state: str,
    seconds: float,
    forward_after: int,
    min_hops: int,
    min_apex: float,
) -> None:
    from jimi_bringup.demo_graph import run_graph

    for key, value in ros_env.items():
        monkeypatch.setenv(key, value)
    result = run_graph(
        tmp_path,
        GraphRun(seconds=seconds, state=state, forward_after_hops=forward_after, lockstep=True),
    )
    assert result['launch_exit_code'] == 0, (tmp_path / 'graph_launch.log').read_text()
    assert result['robot_started'], (tmp_path / 'graph_launch.log').read_text()
    assert result['falls'] == 0 and result['controller_safety_state_at_end'] == 1, result
    assert result['hops'] >= min_hops, result
    assert result['forward_command_at_hop'] == forward_after
    assert result['mean_forward_speed_m_s'] is not None and result['mean_forward_speed_m_s'] > 0.2
    assert min_apex <= result['mean_apex_height_m'] <= 0.15, result  # commanded 0.10 m
    assert result['messages_known_lost'] == 0 and result['messages_recorded'] > 10_000


def hops_without_a_fall(tmp_path: Path, run: GraphRun, min_hops: int) -> tuple[dict, str]:
    """Run the graph; it started, ended cleanly, hopped min_hops or more and is still armed."""
    from jimi_bringup.demo_graph import run_graph

    result = run_graph(tmp_path, run)
    log = (tmp_path / 'graph_launch.log').read_text(errors='replace')
    assert result['launch_exit_code'] == 0, log
    assert result['robot_started'], log
    assert result['falls'] == 0 and result['controller_safety_state_at_end'] == 1, result
    assert result['hops'] >= min_hops, result
    return result, log


@pytest.mark.e2e
@pytest.mark.slow
def test_jimi_keeps_hopping_with_a_fifth_of_the_board_states_lost(
    ros_env: dict[str, str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """20 % of each actuator's states lost (the packet-loss case), lockstep, ideal actuators:
    the torque loops answer the 800 Hz that arrive (above their min_rate) and JIMI hops on."""
    for key, value in ros_env.items():
        monkeypatch.setenv(key, value)
    run = GraphRun(
        seconds=150.0, until_hops=10, state='ground_truth', forward_after_hops=1000,
        simulator_parameters=(('status_loss', 0.2),), lockstep=True,
    )  # fmt: skip
    result, _ = hops_without_a_fall(tmp_path, run, min_hops=8)
    assert result['messages_known_lost'] == 0


@pytest.mark.e2e
@pytest.mark.slow
def test_jimi_hops_through_the_real_driver_over_udp_in_lockstep(
    ros_env: dict[str, str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """source:=sim_udp: the simulated HypoSEAs behind emulated boards and a Vicon stream on
    loopback UDP, read by the real motor_board_driver and vicon_bridge, the board emulator in
    lockstep with the graph. JIMI hops in place on the HypoSEA gait (6 cm apex), and the bag
    holds every contract topic, read back whole by rosbags and mcap."""
    from test_launch_robot_e2e import check_bag

    for key, value in ros_env.items():
        monkeypatch.setenv(key, value)
    # Lockstep runs at the machine's pace: run to 12 hops, within 150 s on a slow machine.
    run = GraphRun(
        seconds=150.0, until_hops=12, state='estimated', actuators='hyposea', source='sim_udp',
        forward_after_hops=1000,  # in place only: forward over DDS on HypoSEAs falls (CONTROL.md)
        lockstep=True,
    )  # fmt: skip
    result, log = hops_without_a_fall(tmp_path, run, min_hops=8)
    assert 0.03 <= result['mean_apex_height_m'] <= 0.09, result  # commanded 0.06 m
    # Each costs 1 s of wall. Not start-up only: on a fast machine the gate also times out on
    # joint_torque_command every ~1.3 s of wall (18-25 warnings, 20-34 timeouts a run seen
    # here, with and without the real-time changes); a graph that stops answering has many more.
    assert result['lockstep_timeouts'] <= 45, result
    assert result['messages_known_lost'] == 0
    assert result['robot_state_rate_hz_sim'] > 400.0  # 500 Hz in sim time
    assert result['actuator_estimate_rate_hz_sim'] > 800.0  # one per 1 kHz STATUS
    check_bag(tmp_path / 'graph', log)
    # the driver's and the bridge's topics came over UDP: their stamps are the board and
    # Vicon clocks of the emulator (sim time), not wall time
    assert 'emulated encoder calibration written' in log
    assert result['sim_time_s'] > 3.0 and result['real_time_factor'] < 1.0


def _messages(bag: Path, topic: str) -> list:
    """Every message of a topic in the bag, deserialized, in bag order."""
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        found = reader.messages(connections=conns)
        return [reader.deserialize(raw, c.msgtype) for c, _, raw in found]


def _rate(bag: Path, topic: str) -> float:
    """Messages per second of a topic over the span of their header stamps [Hz]."""
    stamps = sorted(
        m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in _messages(bag, topic)
    )
    return (len(stamps) - 1) / (stamps[-1] - stamps[0]) if len(stamps) > 1 else 0.0


def _last_diagnostics(bag: Path, prefix: str) -> dict[str, dict[str, str]]:
    """The last key-values of every diagnostics status whose name starts with `prefix`."""
    last: dict[str, dict[str, str]] = {}
    for array in _messages(bag, '/diagnostics'):
        for st in array.status:
            if st.name.startswith(prefix):
                last[st.name] = {kv.key: kv.value for kv in st.values}
    return last


def _held_real_time(result: dict) -> list[str]:
    """The run went on the wall clock and recorded everything; its capacity shortfalls.

    On the wall clock, not lockstep: the simulation never waited for the graph. A factor under
    1 is a starved simulator, which is the host's capacity: under realtime:= the simulator
    yields to the graph and the recorder by design (SCHED_FIFO 40 below 50 and 45). Messages
    the recorder counted as lost are a shortfall of the same kind (it is below the graph; 232
    lost on a host at 489 us per period): counted, never silent, and judged with the host's
    speed like the rest.
    """
    assert 'lockstep:=false' in result['command'].split(), result
    assert result['real_time_factor'] <= 1.1, result
    assert result['messages_recorded'] > 10_000, result
    slow = []
    if result['real_time_factor'] < 0.9:
        slow.append(f'real-time factor {result["real_time_factor"]} (needs >= 0.9)')
    if result['messages_known_lost'] != 0:
        slow.append(f'recorder lost {result["messages_known_lost"]} messages (needs 0)')
    return slow


REAL_TIME_HOST_US = 280.0
"""Largest per-period work of the 1 kHz path on this host (bench/cpu_budget.py's fast path,
measured just before the run) at which the real-time tests judge the graph's capacity. The
composed graph is one Python process: it took 0.59 CPU s/s at 241 us (docs/BENCHMARKS.md), so
at 280 us it needs ~0.69 of its one core, beside the simulator or the board emulator on the
other; on a slower (or loaded, shared) host it cannot keep 1 kHz by construction (at 330 us the
estimators fell to 387 and 584 Hz), and the shortfall is reported as a skip with its figures."""


def _host_fast_path_us() -> float:
    """bench/cpu_budget.py's fast path on this host now [us per 1 ms period] (~6 s)."""
    bench = Path(__file__).resolve().parents[2] / 'bench'
    spec = importlib.util.spec_from_file_location('jimi_bench_cpu_budget', bench / 'cpu_budget.py')
    assert spec is not None and spec.loader is not None, bench
    module = importlib.util.module_from_spec(spec)
    sys.path.insert(0, str(bench))  # for its own `from common import ...`
    try:
        spec.loader.exec_module(module)
    finally:
        sys.path.remove(str(bench))
    return float(module.run(1.0, 500.0)['total_us_per_period']['fast'])


def _capacity_shortfalls(bag: Path, torque_loops: bool) -> list[str]:
    """What the graph did not keep up with: estimator rates, torque loops starved."""
    out = []
    rate = _rate(bag, '/robot_state')
    if not rate > 400.0:
        out.append(f'robot_state at {rate:.0f} Hz (needs > 400 of 500)')
    rate = _rate(bag, '/actuators/hip/estimate')
    if not rate > 800.0:
        out.append(f'actuators/hip/estimate at {rate:.0f} Hz (needs > 800: one per sample)')
    if torque_loops:
        loops = _last_diagnostics(bag, 'hyposea_torque_controller')
        assert len(loops) == 2, loops  # hip and knee
        starved = {k: v['states_handled_too_rarely'] for k, v in loops.items()}
        if any(n != '0' for n in starved.values()):
            out.append(f'torque loops states_handled_too_rarely {starved} (needs 0)')
    return out


def _judge_capacity(shortfalls: list[str], host_us: float) -> None:
    """Fail on a shortfall; on a host slower than REAL_TIME_HOST_US skip with the figures."""
    if not shortfalls:
        return
    if host_us > REAL_TIME_HOST_US:
        pytest.skip(
            f'real-time capacity not judged: this host runs the 1 kHz path in {host_us:.0f} us '
            f'per period (> {REAL_TIME_HOST_US:.0f}, bench/cpu_budget.py), and the graph fell '
            f'short: {"; ".join(shortfalls)}'
        )
    pytest.fail(f'host at {host_us:.0f} us per period: ' + '; '.join(shortfalls))


@pytest.mark.e2e
@pytest.mark.slow
def test_jimi_hops_over_dds_in_real_time(
    ros_env: dict[str, str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """source:=sim on the wall clock, no lockstep (jimi launch's default): the simulator steps
    at real time whether or not the graph keeps up, robot_state_estimator in the loop, the
    controller's own QP deadline. JIMI hops in place, then forward, recorded, nothing lost."""
    for key, value in ros_env.items():
        monkeypatch.setenv(key, value)
    from jimi_bringup.demo_graph import run_graph

    run = GraphRun(seconds=45.0, until_hops=32, state='estimated', forward_after_hops=5)
    host_us = _host_fast_path_us()
    result = run_graph(tmp_path, run)
    log = (tmp_path / 'graph_launch.log').read_text(errors='replace')
    assert result['launch_exit_code'] == 0, log
    assert result['robot_started'], log
    slow = _held_real_time(result)
    # a graph that cannot keep 1 kHz falls: the hops are judged with the capacity
    shortfalls = slow + _capacity_shortfalls(Path(result['bag']), torque_loops=False)
    if result['falls'] != 0 or result['controller_safety_state_at_end'] != 1:
        shortfalls.append(f'{result["falls"]} falls, {result["controller_safety_reason_at_end"]}')
    if result['hops'] < 30:
        shortfalls.append(f'{result["hops"]} hops (needs 30)')
    speed = result['mean_forward_speed_m_s']
    if result['forward_command_at_hop'] != 5 or speed is None or not speed > 0.2:
        shortfalls.append(f'forward at hop {result["forward_command_at_hop"]}, {speed} m/s')
    _judge_capacity(shortfalls, host_us)


@pytest.mark.e2e
@pytest.mark.slow
def test_the_real_driver_over_udp_keeps_real_time_on_hyposeas(
    ros_env: dict[str, str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """source:=sim_udp on the wall clock: the emulated boards send a STATUS every 1 ms whether
    or not the graph keeps up, as the robot's do, and the Vicon stream comes 5-10 ms late. The
    graph keeps their pace (estimators at their rates, the torque loops never starved), the
    controller hops the HypoSEA gait, everything is recorded and nothing is lost.

    Not asserted: a hop count. In real time the HypoSEA gait falls within its first 3-6 hops
    in about a third of the runs (9 of 24 measured); the runs that pass those hop on, 80-150
    hops in 40-75 s. The gait's margin on HypoSEAs is docs/CONTROL.md's open item."""
    from test_launch_robot_e2e import check_bag

    for key, value in ros_env.items():
        monkeypatch.setenv(key, value)
    run = GraphRun(
        seconds=30.0, until_hops=12, state='estimated', actuators='hyposea', source='sim_udp',
        forward_speed=0.25, forward_after_hops=5,
    )  # fmt: skip
    from jimi_bringup.demo_graph import run_graph

    host_us = _host_fast_path_us()
    result = run_graph(tmp_path, run)
    log = (tmp_path / 'graph_launch.log').read_text(errors='replace')
    assert result['launch_exit_code'] == 0, log
    assert result['robot_started'], log
    state = result['controller_safety_state_at_end']
    assert state in (1, 3, 4), result  # armed, safe on a stale state, or fallen
    slow = _held_real_time(result)
    if state == 3:  # SAFETY_STALE_STATE: the graph fell behind and the controller went safe
        slow.append(f'controller safe at the end: {result["controller_safety_reason_at_end"]}')
    check_bag(tmp_path / 'graph', log, without=('/clock',))  # no sim time in real time
    # The Vicon stream arrives 5-10 ms after capture (uniform): the latency found from the
    # bag's Vicon and encoder joint angles is their mean, whatever the bridge was told, plus
    # the bridge's own receive delay (1-2 ms measured on a loaded 2-core host).
    from jimi_bringup.vicon_latency import measure_latency

    latency = measure_latency(Path(result['bag']))
    assert latency.recorded_latency == pytest.approx(0.0075)  # robot.launch.yaml's default
    assert 0.006 <= latency.latency <= 0.0125, latency
    print(f'real time on HypoSEAs: {result["hops"]} hops, {result["falls"]} falls, Vicon '
          f'latency {latency.latency * 1e3:.2f} ms, host {host_us:.0f} us')  # fmt: skip
    _judge_capacity(slow + _capacity_shortfalls(Path(result['bag']), torque_loops=True), host_us)


def test_estimator_figures_are_rates_per_sim_second_and_rejections_summed() -> None:
    from jimi_bringup.demo_graph import estimator_figures

    topics = [
        SimpleNamespace(topic='/robot_state', count=5000),
        SimpleNamespace(topic='/actuators/hip/estimate', count=10_000),
    ]
    diag = {
        'robot_state_estimator': {'rejected_inputs': '2'},
        'hyposea_estimator: hip': {'rejected_nonfinite': '1', 'rejected_backwards': '3'},
        'hyposea_estimator: knee': {'rejected_nonfinite': '0', 'rejected_backwards': '0'},
    }
    figures = estimator_figures(topics, diag, 10.0)
    assert figures == {
        'robot_state_rate_hz_sim': 500.0,
        'actuator_estimate_rate_hz_sim': 1000.0,
        'estimator_rejected_inputs': 6,
    }
    assert estimator_figures([], {}, 0.0)['robot_state_rate_hz_sim'] is None


def test_sim_udp_graph_runs_hyposeas_on_private_ports(tmp_path: Path) -> None:
    import yaml

    run = GraphRun(actuators='hyposea', state='estimated', source='sim_udp')
    cmd = launch_command(tmp_path / 'bag', run)
    args = cmd[cmd.index('robot') + 1 :]
    assert {'source:=sim_udp', 'lockstep:=false', 'arm:=true'} <= set(args)  # real time
    assert not any(a.startswith('ground_truth:=') for a in args)
    boards = yaml.safe_load((tmp_path / 'boards.yaml').read_text())['boards']
    overrides = yaml.safe_load((tmp_path / 'overrides.yaml').read_text())
    vicon = overrides['/**/board_emulator']['ros__parameters']['vicon_port']
    assert overrides['/**/vicon_bridge']['ros__parameters']['port'] == vicon
    ports = [b['port'] for b in boards.values()] + [vicon]
    assert len(set(ports)) == 3 and 47011 not in ports  # not the shipped ones
    assert f'boards_file:={tmp_path / "boards.yaml"}' in args
    with pytest.raises(ValueError, match="sim_udp with actuators 'ideal'"):
        GraphRun(source='sim_udp', state='estimated')
    with pytest.raises(ValueError, match="state 'ground_truth'"):
        GraphRun(source='sim_udp', actuators='hyposea')
    with pytest.raises(ValueError, match="graph source 'udp'"):
        GraphRun(source='udp')


def test_graph_runs_in_lockstep_only_when_asked(tmp_path: Path) -> None:
    for source, actuators, state in (
        ('sim_udp', 'hyposea', 'estimated'),
        ('sim', 'ideal', 'ground_truth'),
    ):
        default = launch_command(
            tmp_path / 'bag', GraphRun(source=source, actuators=actuators, state=state)
        )
        assert 'lockstep:=false' in default and 'lockstep:=true' not in default
        asked = launch_command(
            tmp_path / 'bag',
            GraphRun(source=source, actuators=actuators, state=state, lockstep=True),
        )
        assert 'lockstep:=true' in asked


def test_occlusion_report_reads_hops_and_the_stale_pose_window_from_a_bag(tmp_path: Path) -> None:
    from rclpy.serialization import serialize_message
    from rosbags.rosbag2 import StoragePlugin, Writer

    from jimi_bringup.bag import typestore
    from jimi_bringup.demo_graph import occlusion_report
    from jimi_msgs.msg import ControllerStatus, RobotState  # type: ignore[attr-defined]

    store = typestore.workspace_typestore()
    bag = tmp_path / 'bag'
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        status = writer.add_connection(
            '/controller/status', 'jimi_msgs/msg/ControllerStatus', typestore=store
        )
        state = writer.add_connection('/robot_state', 'jimi_msgs/msg/RobotState', typestore=store)
        for k in range(200):  # 2.0 .. 3.99 s at 100 Hz, one hop every 0.25 s
            t = 2.0 + 0.01 * k
            stamp = {'sec': int(t), 'nanosec': round((t - int(t)) * 1e9)}
            msg = ControllerStatus(hop_count=int((t - 2.0) / 0.25))
            msg.header.stamp.sec, msg.header.stamp.nanosec = stamp['sec'], stamp['nanosec']
            writer.write(status, k * 10_000_000, serialize_message(msg))
            hidden = 3.02 <= t <= 3.31
            rs = RobotState(
                status_flags=RobotState.STATUS_POSE_STALE if hidden else RobotState.STATUS_OK,
                pose_age=(t - 3.0) if hidden else 0.004,
            )
            rs.header.stamp.sec, rs.header.stamp.nanosec = stamp['sec'], stamp['nanosec']
            writer.write(state, k * 10_000_000, serialize_message(rs))
    report = occlusion_report(bag, 3.0, 0.3)
    assert report['occlusion_s'] == [3.0, 3.3]
    assert report['hops_before_occlusion'] == 3  # the last status before 3.0 s: 2.99 s
    assert report['hops_at_end'] == 7
    assert report['pose_stale_from_to_s'] == [3.02, 3.31]
    assert report['max_pose_age_s'] == pytest.approx(0.31, abs=0.011)
