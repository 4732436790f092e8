"""``jimi demo [-o DIR]``: the main demo (``make demo``).

1. Hopping: the chapter-5 controller on the simulator in lockstep (jimi_bringup.hopping_demo):
   JIMI hops in place, then forward at 0.5 m/s; every step is recorded to ``DIR/hopping``
   (rosbag2 MCAP) and drawn as the thesis' Fig 3.8 dashboard (``DIR/dashboard.png``).
2. The graph: ``jimi launch robot source:=sim_udp arm:=true record:=true`` -- emulated UDP
   motor boards and Vicon stream behind the real driver and bridge, the estimators and the
   controllers as separate processes over DDS -- recorded to ``DIR/graph`` for a while.
3. ``DIR/summary.json``: hops, falls, mean apex height, mean forward speed, friction-cone
   violations, loop rates and overruns, messages recorded and known lost, for both parts.
"""

from __future__ import annotations

import argparse
from datetime import datetime
import json
import math
import os
from pathlib import Path
import re
import signal
import subprocess
import sys
import time
from typing import Any

from jimi_bringup.cli.errors import CliError

HELP = 'Run the main demo: JIMI hops (recorded, dashboard), then the whole graph over DDS.'


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``jimi demo``."""
    parser.add_argument('-o', '--output', default='', help='run folder (default runs/demo/<time>)')
    parser.add_argument('--in-place', type=float, default=6.0, help='hopping in place [s sim]')
    parser.add_argument('--forward', type=float, default=8.0, help='hopping forward [s sim]')
    parser.add_argument('--speed', type=float, default=0.5, help='forward speed command [m/s]')
    parser.add_argument('--graph-seconds', type=float, default=25.0, help='DDS graph run [s]')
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


def _graph(out: Path, seconds: float) -> dict[str, Any]:
    from jimi_bringup.bag.info import bag_info
    from jimi_bringup.plotting.bagread import read_series

    bag = out / 'graph'
    log = out / 'graph_launch.log'
    print(
        f'demo: 2/2 graph: jimi launch robot source:=sim_udp for {seconds:g} s (log {log})',
        flush=True,
    )
    cmd = [
        sys.executable,
        '-m',
        'jimi_bringup.cli.main',
        'launch',
        'robot',
        'source:=sim_udp',
        'arm:=true',
        'record:=true',
        f'bag:={bag}',
    ]
    with log.open('w') as f:
        proc = subprocess.Popen(cmd, stdout=f, stderr=subprocess.STDOUT, env=dict(os.environ))
        time.sleep(seconds)
        proc.send_signal(signal.SIGINT)
        try:
            code = proc.wait(timeout=60.0)
        except subprocess.TimeoutExpired:
            proc.kill()
            code = proc.wait()
    text = log.read_text(errors='replace')
    lost = re.findall(r'total: (\d+) written, (\d+) known lost', text)
    if not bag.exists():
        return {'bag': None, 'launch_exit_code': code, 'error': f'no bag written; see {log}'}
    info = bag_info(bag)
    duration = max((info.end_ns - info.start_ns) * 1e-9, 1e-9)
    counts = {t.topic: t.count for t in info.topics}

    def rate(topic: str) -> float:
        return round(counts.get(topic, 0) / duration, 1)

    status = (
        {
            s.name: s
            for s in read_series(
                bag,
                [
                    'controller/status/hop_count',
                    'controller/status/step_overruns',
                    'controller/status/safety_state',
                ],
                progress=False,
            )
        }
        if counts.get('/controller/status')
        else {}
    )

    def last(name: str) -> float | None:
        s = status.get(name)
        return float(s.values[-1]) if s is not None and len(s.values) else None

    return {
        'bag': str(bag),
        'launch_exit_code': code,
        'duration_s': round(duration, 2),
        'hops': last('controller/status/hop_count'),
        'controller_safety_state_at_end': last('controller/status/safety_state'),
        'control_step_overruns': last('controller/status/step_overruns'),
        'rates_hz': {
            'actuator_state_knee': rate('/actuators/knee/state'),
            'estimator_knee': rate('/actuators/knee/estimate'),
            'robot_state': rate('/robot_state'),
            'joint_torque_command (control loop)': rate('/joint_torque_command'),
            'actuator_command_knee': rate('/actuators/knee/command'),
        },
        'messages_recorded': info.message_count,
        'messages_known_lost': int(lost[-1][1]) if lost else None,
    }


def run(args: argparse.Namespace) -> int:
    """Run both parts, write summary.json, print where everything is."""
    root = os.environ.get('JIMI_WORKSPACE', '.')
    out = Path(args.output or Path(root) / 'runs' / 'demo' / f'{datetime.now():%Y%m%d_%H%M%S}')
    if out.exists() and any(out.iterdir()):
        raise CliError(f'output folder exists and is not empty: {out}')
    out.mkdir(parents=True, exist_ok=True)
    summary: dict[str, Any] = {'hopping': _hopping(out, args)}
    if not args.skip_graph:
        summary['graph'] = _graph(out, args.graph_seconds)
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
            f'demo: graph: {g.get("hops")} hops, rates {g.get("rates_hz")}, '
            f'{g.get("messages_recorded")} messages recorded, '
            f'{g.get("messages_known_lost")} known lost'
        )
    print(
        f'demo: bag {h["bag"]}\ndemo: summary {out / "summary.json"}\n'
        f'demo: dashboard {h["dashboard"]}',
        flush=True,
    )
    return 0 if not h['falls'] else 1
