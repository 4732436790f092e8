"""The whole graph in real time on this machine: hops, falls, losses and CPU per process.

    python bench/realtime_graph.py [--seconds 75] [--repeats 2] [--sources sim_udp sim]
        [--scheduling realtime normal] [--json]

Each run is jimi_bringup.demo_graph without lockstep, as `jimi demo` and `jimi launch` run by
default: `jimi launch robot source:=<source> arm:=true record:=true` with the HypoSEA gait
(config/overrides/hyposea_gait.yaml), robot_state_estimator in the loop, cmd_vel 0.25 m/s
after 5 hops, everything recorded (profile all). The simulation keeps the wall clock whether
or not the graph keeps up:

- sim_udp: the board emulator's boards send a STATUS every 1 ms, its Vicon stream 500 Hz
  frames 5-10 ms late; the jimi_robot container runs the real driver, the Vicon bridge, both
  estimators and both controllers (the hardware-side graph);
- sim: the simulator publishes the driver's topics; the container runs the estimators and
  controllers.

Each source runs under both schedulings of `jimi launch robot`, interleaved: realtime:=true
(the default: SCHED_FIFO 60 for the board emulator or simulator, 50 for the container) and
realtime:=false (the normal scheduler); result keys `<source>` and `<source>_normal`.

Per run: hops, falls (and at which hop), real-time factor, apex, forward speed, messages
recorded and known lost, the CPU seconds per wall second of every process. Summary: runs
that hopped 100 hops or more without a fall, falls, and the largest CPU of the container
(`hardware_graph_cpu_s_per_s`; on the robot the emulator or simulator is not there).
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import sys
import tempfile
from typing import Any

sys.path.insert(0, os.path.dirname(__file__))
from common import emit, machine

from jimi_bringup.demo_graph import GraphRun, run_graph

SCHEDULING = ('realtime', 'normal')
CONTAINER = 'jimi_robot'  # the process of the hardware-side graph (robot.launch.yaml)
KEPT = (
    'hops', 'falls', 'controller_safety_reason_at_end', 'real_time_factor',
    'mean_apex_height_m', 'mean_forward_speed_m_s', 'friction_cone_violations', 'qp_failures',
    'messages_recorded', 'messages_known_lost', 'cpu_s_per_sim_s',
)  # fmt: skip


def one_run(source: str, seconds: float, realtime: bool = True) -> dict[str, Any]:
    """One real-time run of `seconds` wall seconds after the release; its figures."""
    run = GraphRun(
        seconds=seconds, state='estimated', actuators='hyposea', source=source,
        forward_speed=0.25, forward_after_hops=5, lockstep=False, realtime=realtime,
    )  # fmt: skip
    with tempfile.TemporaryDirectory(prefix='jimi_realtime_') as tmp:
        result = run_graph(Path(tmp), run)
    out = {k: result.get(k) for k in KEPT}
    if result.get('error'):
        out['error'] = result['error']
    return out


def summarize_runs(source: str, runs: list[dict[str, Any]]) -> dict[str, Any]:
    """Counts over the runs of one source."""
    cpu = [r['cpu_s_per_sim_s'].get(CONTAINER) for r in runs if r.get('cpu_s_per_sim_s')]
    return {
        'runs': len(runs),
        'runs_100_hops_no_fall': sum(1 for r in runs if not r['falls'] and r['hops'] >= 100),
        'falls': sum(int(r['falls'] or 0) for r in runs),
        'hops': [r['hops'] for r in runs],
        'messages_known_lost': sum(int(r['messages_known_lost'] or 0) for r in runs),
        'hardware_graph_cpu_s_per_s': max((c for c in cpu if c is not None), default=None),
        'container_nodes': 'driver, Vicon bridge, estimators, controllers'
        if source == 'sim_udp'
        else 'estimators, controllers',
    }


def main() -> None:
    """Command line."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seconds', type=float, default=75.0, help='wall time per run [s]')
    parser.add_argument('--repeats', type=int, default=2, help='runs per source [-]')
    parser.add_argument('--sources', nargs='+', default=['sim_udp', 'sim'])
    parser.add_argument(
        '--scheduling', nargs='+', default=['realtime', 'normal'], choices=SCHEDULING,
        help="realtime: launch's default realtime:=true; normal: realtime:=false (interleaved)",
    )  # fmt: skip
    parser.add_argument('--quick', action='store_true', help='one 40 s run per source')
    parser.add_argument('--json', action='store_true', help='one JSON object')
    args = parser.parse_args()
    seconds, repeats = (40.0, 1) if args.quick else (args.seconds, args.repeats)
    result: dict[str, Any] = {'seconds_per_run': seconds}
    for source in args.sources:
        runs: dict[str, list[dict[str, Any]]] = {mode: [] for mode in args.scheduling}
        for _ in range(repeats):  # interleaved: the machine's drift falls on both alike
            for mode in args.scheduling:
                runs[mode].append(one_run(source, seconds, realtime=mode == 'realtime'))
        for mode, done in runs.items():
            per_run = {f'run{k + 1}': r for k, r in enumerate(done)}  # flat keys on the page
            key = source if mode == 'realtime' else f'{source}_{mode}'
            result[key] = summarize_runs(source, done) | per_run
    result['machine'] = machine()
    emit('realtime_graph', result, args.json)


if __name__ == '__main__':
    main()
