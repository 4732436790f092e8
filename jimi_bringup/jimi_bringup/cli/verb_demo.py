"""``jimi demo [-o DIR]``: the main demo (``make demo``).

1. Hopping: the chapter-5 controller on the simulator in lockstep (jimi_bringup.hopping_demo):
   JIMI hops in place, then forward at 0.5 m/s; every step is recorded to ``DIR/hopping``
   (rosbag2 MCAP) and drawn as the thesis' Fig 3.8 dashboard (``DIR/dashboard.png``).
2. The graph (jimi_bringup.demo_graph): ``jimi launch robot source:=sim_udp arm:=true
   record:=true`` in real time -- the simulated HypoSEAs behind emulated motor boards and a
   Vicon stream on loopback UDP, sending on the wall clock as the robot's boards do; the real
   driver and Vicon bridge, the estimators and controllers in the jimi_robot container, over
   DDS and UDP -- JIMI hops in place, then forward; recorded to ``DIR/graph`` and drawn as
   ``DIR/dashboard_graph.png`` (from the estimated state). ``--graph-source sim`` runs the
   topic-level swap (the simulator publishing the driver's topics) instead;
   ``--graph-lockstep`` makes the simulation wait for the graph (a loaded machine).
3. ``DIR/summary.json``: hops, falls, mean apex height, mean forward speed, friction-cone
   violations, loop rates and overruns, real-time factor, CPU per process, messages recorded
   and known lost, for both parts.
"""

from __future__ import annotations

import argparse
from datetime import datetime
import json
import math
import os
from pathlib import Path
from typing import Any

from jimi_bringup.cli.errors import CliError

HELP = 'Run the main demo: JIMI hops (recorded, dashboard), then the whole graph over DDS.'
GROUP = 'project'  # the suite's own tool, not a ros2cli verb
HYPOSEA_GRAPH_SPEED = 0.25  # [m/s] forward over DDS on HypoSEAs (0.5 falls: docs/CONTROL.md)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``jimi demo``."""
    parser.add_argument('-o', '--output', default='', help='run folder (default runs/demo/<time>)')
    parser.add_argument('--in-place', type=float, default=6.0, help='hopping in place [s sim]')
    parser.add_argument('--forward', type=float, default=8.0, help='hopping forward [s sim]')
    parser.add_argument('--speed', type=float, default=0.5, help='forward speed command [m/s]')
    parser.add_argument('--graph-seconds', type=float, default=60.0, help='DDS graph run [s wall]')
    parser.add_argument(
        '--graph-state',
        default='estimated',
        choices=['estimated', 'ground_truth'],
        help="the controller's robot_state: robot_state_estimator's, or the simulator's truth",
    )
    parser.add_argument(
        '--graph-forward-after', type=int, default=5, help='DDS part: hops before cmd_vel'
    )
    parser.add_argument(
        '--graph-speed',
        type=float,
        default=None,
        help='DDS part: forward speed command [m/s]; default 0.25 on HypoSEAs (over DDS they '
        'fall at 0.5, docs/CONTROL.md), else --speed',
    )
    parser.add_argument(
        '--graph-source',
        default='sim_udp',
        choices=['sim_udp', 'sim'],
        help='DDS part: HypoSEA boards behind the real driver over UDP, or the simulator '
        "publishing the driver's topics",
    )
    parser.add_argument(
        '--graph-actuators',
        default=None,
        choices=['ideal', 'hyposea'],
        help='the simulated joints in the DDS part: torque sources, or the simulated HypoSEAs '
        '(with config/overrides/hyposea_gait.yaml); default hyposea for sim_udp (its only '
        'choice), ideal for sim',
    )
    parser.add_argument(
        '--graph-lockstep',
        action='store_true',
        help='DDS part: the simulation waits for the graph after every step (slower than real '
        'time, the same loop on a loaded machine); default: real time on the wall clock',
    )
    parser.add_argument('--skip-graph', action='store_true', help='only the hopping part')


def _hopping(out: Path, args: argparse.Namespace) -> dict[str, Any]:
    from jimi_bringup.hopping_demo import run_hopping
    from jimi_bringup.plotting.dashboard import dashboard_data
    from jimi_bringup.plotting.render import render_dashboard

    print(
        f'demo: 1/2 hopping: {args.in_place:g} s in place, {args.forward:g} s forward at '
        f'{args.speed:g} m/s (controller + simulator in lockstep at 1 kHz)',
        flush=True,
    )
    r = run_hopping(
        out / 'hopping', in_place_s=args.in_place, forward_s=args.forward, forward_speed=args.speed
    )
    dash = dashboard_data(r.bag, 'design', progress=False)
    png = render_dashboard(dash, out / 'dashboard.png')
    apex = [a for a in r.apex_heights[3:] if math.isfinite(a)]
    return {
        'bag': str(r.bag),
        'dashboard': str(png),
        'sim_time_s': round(r.sim_time, 3),
        'wall_time_s': round(r.wall_time, 2),
        'hops': r.hops,
        'falls': int(r.fallen),
        'fall_reason': r.fall_reason,
        'mean_apex_height_m': round(sum(apex) / len(apex), 4) if apex else None,
        'mean_speed_in_place_m_s': round(r.mean_speed_in_place, 3),
        'mean_forward_speed_m_s': round(r.mean_speed_forward, 3),
        'friction_cone_violations': r.cone_violations,
        'qp_failures': r.qp_failures,
        'control_rate_hz': round(r.control_rate, 1),
        'messages_recorded': r.messages,
        'messages_known_lost': 0,
        'empty_dashboard_panels': dash.summary().get('empty_panels', []),
    }


def _graph_run(args: argparse.Namespace) -> Any:
    """The DDS part's GraphRun of the arguments (checked before anything runs)."""
    from jimi_bringup.demo_graph import GraphRun

    actuators = args.graph_actuators or ('hyposea' if args.graph_source == 'sim_udp' else 'ideal')
    try:
        return GraphRun(
            seconds=args.graph_seconds,
            state=args.graph_state,
            actuators=actuators,
            source=args.graph_source,
            forward_speed=args.graph_speed
            if args.graph_speed is not None
            else (HYPOSEA_GRAPH_SPEED if actuators == 'hyposea' else args.speed),
            forward_after_hops=args.graph_forward_after,
            lockstep=args.graph_lockstep,
        )
    except ValueError as exc:
        raise CliError(str(exc)) from None


def _graph(out: Path, run: Any) -> dict[str, Any]:
    from jimi_bringup.demo_graph import run_graph
    from jimi_bringup.plotting.dashboard import dashboard_data
    from jimi_bringup.plotting.render import render_dashboard

    print(
        f'demo: 2/2 graph: jimi launch robot source:={run.source} '
        f'lockstep:={"true" if run.lockstep else "false"} arm:=true for '
        f'{run.seconds:g} s, state {run.state}, {run.actuators} actuators, forward '
        f'{run.forward_speed:g} m/s after {run.forward_after_hops} hops '
        f'(log {out / "graph_launch.log"})',
        flush=True,
    )
    result = run_graph(out, run)
    if result.get('bag'):  # the Fig 3.8 dashboard of the DDS run too (estimated state)
        dash = dashboard_data(result['bag'], 'design', progress=False)
        result['dashboard'] = str(render_dashboard(dash, out / 'dashboard_graph.png'))
        result['empty_dashboard_panels'] = dash.summary().get('empty_panels', [])
    return result


def run(args: argparse.Namespace) -> int:
    """Run both parts, write summary.json, print where everything is."""
    graph = None if args.skip_graph else _graph_run(args)
    root = os.environ.get('JIMI_WORKSPACE', '.')
    out = Path(args.output or Path(root) / 'runs' / 'demo' / f'{datetime.now():%Y%m%d_%H%M%S}')
    if out.exists() and any(out.iterdir()):
        raise CliError(f'output folder exists and is not empty: {out}')
    out.mkdir(parents=True, exist_ok=True)
    summary: dict[str, Any] = {'hopping': _hopping(out, args)}
    if graph is not None:
        summary['graph'] = _graph(out, graph)
    (out / 'summary.json').write_text(json.dumps(summary, indent=2))
    h = summary['hopping']
    print(
        f'demo: hopping: {h["hops"]} hops, {h["falls"]} falls, mean apex '
        f'{h["mean_apex_height_m"]} m, forward {h["mean_forward_speed_m_s"]} m/s, '
        f'{h["friction_cone_violations"]} friction-cone violations, control '
        f'{h["control_rate_hz"]} Hz (lockstep)'
    )
    if 'graph' in summary:
        g = summary['graph']
        print(
            f'demo: graph: {g.get("hops")} hops, {g.get("falls")} falls in '
            f'{g.get("sim_time_s")} s sim ({g.get("real_time_factor")}x real time), mean apex '
            f'{g.get("mean_apex_height_m")} m, forward {g.get("mean_forward_speed_m_s")} m/s, '
            f'control {g.get("control_rate_hz_sim")} Hz, robot_state '
            f'{g.get("robot_state_rate_hz_sim")} Hz (sim time), '
            f'{g.get("messages_recorded")} messages recorded, '
            f'{g.get("messages_known_lost")} known lost; CPU s per sim s (per s in real time) '
            f'{g.get("cpu_s_per_sim_s")}; bag {g.get("bag")}; dashboard '
            f'{g.get("dashboard")}'
        )
    print(
        f'demo: bag {h["bag"]}\ndemo: summary {out / "summary.json"}\n'
        f'demo: dashboard {h["dashboard"]}',
        flush=True,
    )
    return 0 if not h['falls'] else 1
