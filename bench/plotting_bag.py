"""Offline plotting throughput: series read, dashboard data, dashboard PNG, CSV, on a bag
the size of a demo run (synthetic, plotting.synthetic: robot_state 500 Hz, actuators 1 kHz,
estimates 250 Hz, controller 500 Hz).

    python bench/plotting_bag.py [--seconds 20] [--repeat 3] [--json]

Figures: wall time per step (median and max over the repeats), messages per second of the
series read, the speed-up of ``max_rate=250`` Hz decimation on the dashboard data, and the
ratio bag duration / dashboard time (> 1 = faster than real time).
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import sys
import tempfile
import time

import numpy as np

from jimi_bringup.plotting.bagread import read_series
from jimi_bringup.plotting.csvio import write_csv
from jimi_bringup.plotting.dashboard import dashboard_data
from jimi_bringup.plotting.render import render_dashboard
from jimi_bringup.plotting.synthetic import write_synthetic_bag

sys.path.insert(0, os.path.dirname(__file__))
from common import emit, machine

SERIES = [
    'robot_state/knee_angle',
    'actuators/knee/state/rotor_angle',
    'actuators/hip/state/spring_deflection',
]


def timed(fn, *args, **kwargs):  # type: ignore[no-untyped-def]
    start = time.perf_counter()
    out = fn(*args, **kwargs)
    return time.perf_counter() - start, out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seconds', type=float, default=20.0, help='bag duration [s]')
    parser.add_argument('--repeat', type=int, default=3)
    parser.add_argument('--json', action='store_true')
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        bag = Path(tmp) / 'bag'
        write_synthetic_bag(
            bag, duration=args.seconds, state_rate=500.0, actuator_rate=1000.0,
            control_rate=500.0,
        )  # fmt: skip
        names = ('read_3_series', 'csv_3_series', 'dashboard_data', 'dashboard_data_250hz')
        names += ('render_png',)
        steps: dict[str, list[float]] = {name: [] for name in names}
        messages = 0
        for _ in range(args.repeat):
            dt, series = timed(read_series, bag, SERIES, progress=False)
            steps['read_3_series'].append(dt)
            dt, _ = timed(write_csv, series, Path(tmp) / 'out.csv')
            steps['csv_3_series'].append(dt)
            dt, dash = timed(dashboard_data, bag, progress=False)
            steps['dashboard_data'].append(dt)
            messages = sum(dash.messages.values())
            dt, _ = timed(dashboard_data, bag, progress=False, max_rate=250.0)
            steps['dashboard_data_250hz'].append(dt)
            dt, _ = timed(render_dashboard, dash, Path(tmp) / 'dash.png')
            steps['render_png'].append(dt)
        read_msgs = sum(dash.messages[t] for t in ('robot_state', 'actuators/knee/state'))
        read_msgs += dash.messages['actuators/hip/state']
    result: dict[str, object] = {
        'bag_seconds': args.seconds,
        'bag_messages': messages,
        'repeats': args.repeat,
    }
    for name, samples in steps.items():
        a = np.asarray(samples)
        result[name] = {'median_s': float(np.median(a)), 'max_s': float(a.max())}
    read_median = float(np.median(steps['read_3_series']))
    dash_median = float(np.median(steps['dashboard_data']))
    result['series_read_msgs_per_s'] = read_msgs / read_median
    result['dashboard_msgs_per_s'] = messages / dash_median
    result['speedup_max_rate_250hz'] = dash_median / float(
        np.median(steps['dashboard_data_250hz'])
    )
    result['realtime_ratio_dashboard'] = args.seconds / (
        dash_median + float(np.median(steps['render_png']))
    )
    result['machine'] = machine()
    emit('plotting_bag', result, args.json)
    return 0


if __name__ == '__main__':
    sys.exit(main())
