"""The whole graph hopping over DDS for a while: falls, losses, resident memory.

    python bench/graph_soak.py [--seconds 300] [--status-loss 0.2] [--state ground_truth]
                               [--lockstep] [--json]
    python bench/graph_soak.py --seconds 75 --status-loss 0 --state estimated --occlude-at 3.0

Runs jimi_bringup.demo_graph (jimi launch robot source:=sim arm:=true record:=true, the
jimi_robot container, ideal actuators, forward after 8 hops) in real time, or with
`--lockstep` the simulator waiting for the graph, for `--seconds` of wall time, with the
simulator dropping each board's status with probability `--status-loss` (the 20 %
packet-loss case), and reports hops, falls, sim time, bag messages written and known lost,
lockstep waits, each process's resident memory growth from `--warmup` s to the end, and the
CPU each process spends per simulated second (in real time: per wall second).

`--occlude-at T` hides every Vicon body for 0.3 s from sim time T (the occlusion case):
the report then adds the hops before the occlusion and at the end, and when robot_state
(use `--state estimated`) flagged POSE_STALE.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import sys
import tempfile

sys.path.insert(0, os.path.dirname(__file__))
from common import emit, machine

from jimi_bringup.demo_graph import GraphRun, occlusion_report, run_graph
from jimi_sim.physics.sensors import VICON_BODIES

OCCLUSION = 0.3  # [s] every Vicon body hidden this long


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seconds', type=float, default=300.0, help='wall time [s]')
    parser.add_argument('--status-loss', type=float, default=0.2, help='per status [-]')
    parser.add_argument('--state', default='ground_truth', choices=['ground_truth', 'estimated'])
    parser.add_argument('--warmup', type=float, default=60.0, help='memory baseline at [s]')
    parser.add_argument('--quick', action='store_true', help='60 s, warm-up 30 s')
    parser.add_argument(
        '--occlude-at', type=float, default=None, help='sim time [s] of a 0.3 s Vicon blackout'
    )
    parser.add_argument('--lockstep', action='store_true', help='simulator waits for the graph')
    parser.add_argument('--json', action='store_true')
    args = parser.parse_args()
    seconds, warmup = (60.0, 30.0) if args.quick else (args.seconds, args.warmup)
    parameters: list[tuple[str, object]] = [('status_loss', args.status_loss)]
    if args.occlude_at is not None:
        t0, t1 = args.occlude_at, args.occlude_at + OCCLUSION
        parameters.append(('vicon_occlusions', [f'{b}:{t0}:{t1}' for b in VICON_BODIES]))
    run = GraphRun(
        seconds=seconds,
        state=args.state,
        simulator_parameters=tuple(parameters),
        rss_warmup=warmup,
        lockstep=args.lockstep,
    )
    with tempfile.TemporaryDirectory(prefix='jimi_soak_') as tmp:
        result = run_graph(Path(tmp), run)
        if args.occlude_at is not None and result.get('bag'):
            result |= occlusion_report(Path(result['bag']), args.occlude_at, OCCLUSION)
    result.pop('bag', None)  # deleted with the temporary folder
    rss = result.get('resident_memory_kb', {})
    result['max_memory_growth_percent'] = max(
        (v['growth_percent'] for v in rss.values()), default=None
    )
    result['status_loss'] = args.status_loss
    result['lockstep'] = args.lockstep
    result['machine'] = machine()
    emit('graph_soak', result, args.json)


if __name__ == '__main__':
    main()
