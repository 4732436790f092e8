"""The lab's three hosts, and a stranger, as network namespaces (lab_network.py).

- vicon: the lab's devices, `jimi launch robot source:=sim_udp part:=devices`: the emulated
  motor boards and the Vicon Tracker stream (and, in lockstep, /clock);
- robot: `part:=robot`, the onboard computer: the driver, the Vicon bridge, the estimators and
  controllers in one container (its 1 kHz loop is in-process and over UDP to the boards),
  firewalled to accept only the vicon and workstation hosts;
- workstation: `jimi bag record`, which takes the container's topics as telemetry batches,
  and a live `jimi plot`;
- stranger: a participant with default DDS settings that knows the robot's address.

Discovery is the docs/launch.md lab setting: ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and
ROS_STATIC_PEERS. Lockstep (the emulated boards wait for the graph), so the hops do not ride
on this shared machine's speed.
"""

from __future__ import annotations

import json
from pathlib import Path
import re
import signal
import subprocess
import sys
import threading
import time

from lab_network import LabNetwork, unavailable
import pytest
import yaml

pytestmark = [pytest.mark.e2e, pytest.mark.slow]
PROBES = str(Path(__file__).with_name('lab_probes.py'))
RUNNING = 'board_emulator/pause(False): running'  # arm_robot, once the robot is released
ROBOT_TOPICS = [  # what the workstation records (the robot's own topics, not the devices')
    'actuators/*', 'joint_states', 'vicon/*', 'robot_state', 'joint_torque_command',
    'controller/*', 'diagnostics',
]  # fmt: skip


class Output:
    """A process's stdout lines, read by a thread (searchable while it runs)."""

    def __init__(self, proc: subprocess.Popen[str]) -> None:
        self.proc, self.lines = proc, []
        self.thread = threading.Thread(target=self._read, daemon=True)
        self.thread.start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.append(line)

    @property
    def text(self) -> str:
        return ''.join(self.lines)


def _wait(predicate, timeout: float, procs: list[subprocess.Popen[str]]) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        if any(p.poll() is not None for p in procs):
            return predicate()
        time.sleep(0.5)
    return predicate()


def _hops(out: Output) -> int:
    found = re.findall(r'^hops (\d+)$', out.text, re.MULTILINE)
    return int(found[-1]) if found else 0


def _stop(procs: list[subprocess.Popen[str]]) -> None:
    for proc in procs:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
    for proc in procs:
        try:
            proc.wait(timeout=60)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


@pytest.fixture
def lab():
    why = unavailable()
    if why:
        pytest.skip(f'lab hosts as network namespaces: {why}')
    network = LabNetwork()
    yield network
    network.close()


def _configs(tmp_path: Path, lab: LabNetwork) -> dict[str, Path]:
    """Overrides (HypoSEA gait, lockstep), the boards at the vicon host, the record profile."""
    from jimi_bringup.demo_graph import GraphRun, overrides_file

    run = GraphRun(actuators='hyposea', state='estimated', source='sim_udp', lockstep=True)
    overrides = overrides_file(tmp_path, run)  # also writes tmp_path/boards.yaml
    data = yaml.safe_load(overrides.read_text())
    data['/**/board_emulator']['ros__parameters'].update(
        bind_address=lab.ip['vicon'], vicon_host=lab.ip['robot']
    )
    overrides.write_text(yaml.safe_dump(data))
    boards_file = tmp_path / 'boards.yaml'
    boards = yaml.safe_load(boards_file.read_text())
    for entry in boards['boards'].values():
        entry['address'] = lab.ip['vicon']  # the boards are devices on the lab network
    boards_file.write_text(yaml.safe_dump(boards))
    profile = tmp_path / 'robot_topics.yaml'
    profile.write_text(yaml.safe_dump({'description': 'the robot graph', 'topics': ROBOT_TOPICS}))
    return {'overrides': overrides, 'boards': boards_file, 'profile': profile}


def test_three_hosts_hop_record_and_keep_a_stranger_out(lab, ros_env, tmp_path):
    files = _configs(tmp_path, lab)
    launch = [sys.executable, '-m', 'jimi_bringup.cli.main', 'launch', 'robot',
              'source:=sim_udp', 'lockstep:=true', 'arm:=true',
              f'boards_file:={files["boards"]}', f'calibration_file:={tmp_path / "cal.yaml"}',
              f'overrides:={files["overrides"]}']  # fmt: skip
    env = {
        'robot': lab.dds_env(ros_env, 'robot', ['vicon', 'workstation']),
        'vicon': lab.dds_env(ros_env, 'vicon', ['robot']),
        'workstation': lab.dds_env(ros_env, 'workstation', ['robot']),
    }
    stranger_env = dict(ros_env, ROS_STATIC_PEERS=lab.ip['robot'])
    stranger_env.pop('ROS_AUTOMATIC_DISCOVERY_RANGE', None)  # the default: the whole subnet
    lab.allow_only('robot', ['vicon', 'workstation'])
    text = {'stdout': subprocess.PIPE, 'stderr': subprocess.STDOUT, 'text': True}
    procs: list[subprocess.Popen[str]] = []

    def start(host: str, cmd: list[str], environ: dict[str, str]) -> Output:
        proc = lab.popen(host, cmd, environ, **text)
        procs.append(proc)
        return Output(proc)

    ws_before = lab.received_datagrams('workstation')
    try:
        devices = start('vicon', [*launch, 'part:=devices'], env['vicon'])
        robot = start('robot', [*launch, 'part:=robot', 'record:=false'], env['robot'])
        hops = start('robot', [sys.executable, PROBES, 'hops', '900'], env['robot'])
        bag = tmp_path / 'workstation_bag'
        recorder = start('workstation', [sys.executable, '-m', 'jimi_bringup.cli.main', 'bag',
                         'record', '-o', str(bag), '--profile', str(files['profile'])],
                         env['workstation'])  # fmt: skip
        running = [devices.proc, robot.proc, recorder.proc]
        assert _wait(lambda: RUNNING in robot.text, 240.0, running), robot.text[-4000:]
        # discovery across the hosts: the robot hops, its boards and Vicon on another host
        assert _wait(lambda: _hops(hops) >= 1, 150.0, running), robot.text[-4000:]
        # a stranger that knows the robot's address and the domain, while it hops
        stranger = lab.popen('stranger', [sys.executable, PROBES, 'stranger', '10'],
                             stranger_env, **text)  # fmt: skip
        out, _ = stranger.communicate(timeout=120)
        reach = json.loads(out.strip().splitlines()[-1])
        assert reach['topics'] == [] and reach['services'] == [], reach  # nothing of the robot
        assert reach['status_received'] == 0 and reach['command_subscribers'] == 0, reach
        assert not reach['arm_ready'] and reach['arm_answer'] is None, reach
        assert lab.dropped('robot') > 0  # it tried: the firewall dropped its packets
        # plotting on the workstation: a live plot of the robot's status while it hops
        plot = lab.popen('workstation', [sys.executable, '-m', 'jimi_bringup.cli.main', 'plot',
                         'controller/status/hop_count', '--headless', '--duration', '6',
                         '-o', str(tmp_path / 'live.png'), '--csv', str(tmp_path / 'live.csv')],
                         env['workstation'], **text)  # fmt: skip
        plotted, _ = plot.communicate(timeout=120)
        assert plot.returncode == 0, plotted
        rows = (tmp_path / 'live.csv').read_text().splitlines()[1:]
        assert len(rows) > 10 and (tmp_path / 'live.png').stat().st_size > 0, plotted
        assert _wait(lambda: _hops(hops) >= 3, 150.0, running), robot.text[-4000:]
        # only telemetry crosses to the workstation: the UDP datagrams it receives are a
        # fraction of the messages it records (the 1 kHz topics come in batches)
        ws_datagrams = lab.received_datagrams('workstation') - ws_before
        # the workstation vanishes from the network: the robot hops on
        lab.unplug('workstation')
        at_unplug = _hops(hops)
        assert _wait(lambda: _hops(hops) >= at_unplug + 3, 150.0, [devices.proc, robot.proc]), (
            robot.text[-4000:]
        )
        assert devices.proc.poll() is None and robot.proc.poll() is None
        recorder.proc.send_signal(signal.SIGINT)
        assert recorder.proc.wait(timeout=60) == 0, recorder.text
        recorder.thread.join(timeout=5)
    finally:
        _stop(procs)
    totals = re.findall(r'total: (\d+) written, (\d+) known lost', recorder.text)
    assert totals, recorder.text
    written, lost = (int(v) for v in totals[-1])
    assert lost == 0, recorder.text
    assert 'batches unpacked' in recorder.text, recorder.text
    from rosbags.rosbag2 import Reader

    with Reader(bag) as reader:
        topics = {c.topic for c in reader.connections}
        assert sum(1 for _ in reader.messages()) == written
    assert {'/actuators/hip/state', '/robot_state', '/controller/status'} <= topics, topics
    assert ws_datagrams < 0.1 * written, (ws_datagrams, written)  # 0.055 measured
    print(f'three hosts: {_hops(hops)} hops, {at_unplug} when the workstation left; '
          f'{written} messages recorded from {ws_datagrams} datagrams')  # fmt: skip
