"""Estimator acceptance figures: simulated bag -> `jimi sysid` -> EKF while hopping.

    python bench/estimator_acceptance.py [--json] [--out DIR]

1. jimi_estimator.make_dataset: 60 s bench bag (knee), true parameters TRUE_DEVIATION (not the
   as_built YAML), quantized encoders, current noise, 5 % packet loss; written as MCAP.
2. `jimi sysid` (jimi_estimator.sysid_cli) on it with the known bench load, with
   --write-unseparated: the figures are how close identification gets, also for the
   parameters the record does not separate (a plain `jimi sysid` keeps their priors and says
   so; test_acceptance_sysid_ekf_and_power_balance checks both).
3. The EKF with the identified parameters on 60 s of simulated hopping (seed 8): joint-torque RMS
   error vs the truth and mean unmodelled vs mean electrical power.
The data is from the estimator's own independent truth simulation (simulate.py), not jimi_sim.
"""

from __future__ import annotations

import argparse
import contextlib
import json
from pathlib import Path
import sys
import tempfile
import time

import numpy as np
import yaml

from jimi_description.params import PHI_NAMES, load_robot
from jimi_estimator import sysid_cli
from jimi_estimator.filters import FilterConfig, HypoSeaFilter, Measurement
from jimi_estimator.make_dataset import TRUE_DEVIATION, make_dataset, true_params
from jimi_estimator.phs import with_parameters
from jimi_estimator.simulate import SensorNoise, simulate

LIMITS = {
    'R_m': 0.05,
    'K_T': 0.05,
    'K_e': 0.05,
    'l_p': 0.05,
    'b_r': 0.05,
    'b_j': 0.05,
    'I_r': 0.10,
}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--json', action='store_true')
    parser.add_argument('--out', default='', help='keep bag, YAML and report here')
    args = parser.parse_args()
    folder = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix='jimi_sysid_'))
    folder.mkdir(parents=True, exist_ok=True)
    bag = folder / 'bench_bag'
    if not bag.exists():
        make_dataset(bag, duration=60.0, seed=3, scenario='bench')
    c0 = time.perf_counter()
    with contextlib.redirect_stdout(sys.stderr if args.json else sys.stdout):
        code = sysid_cli.main(
            [
                str(bag),
                '-o',
                str(folder / 'params.yaml'),
                '--report',
                str(folder / 'report.md'),
                '--no-progress',
                '--load-inertia',
                '0.05',
                '--load-mgl',
                '2.0',
                '--write-unseparated',
            ]
        )
    sysid_s = time.perf_counter() - c0
    if code != 0:
        return code
    ident = yaml.safe_load((folder / 'params.yaml').read_text())['actuators']['knee']
    prior = load_robot('as_built').actuators['knee']
    params = with_parameters(prior, {k: ident[k] for k in PHI_NAMES})
    errors = {k: (ident[k] - TRUE_DEVIATION[k]) / TRUE_DEVIATION[k] for k in PHI_NAMES}
    hop = simulate(true_params(prior), 60.0, 'hopping', seed=8, noise=SensorNoise(loss=0.05))
    f = HypoSeaFilter(params, FilterConfig(kind='ekf'))
    err, p_el, p_un = [], [], []
    for k in np.flatnonzero(hop.received):
        e = f.step(
            Measurement(
                hop.stamp[k],
                hop.meas_current[k],
                hop.meas_theta_r[k],
                hop.meas_theta_e[k],
                hop.meas_voltage[k],
            )
        )
        if k > 500 and e.power is not None:
            err.append(e.joint_torque - hop.joint_torque[k])
            p_el.append(e.power.electrical)
            p_un.append(e.power.unmodelled)
    summary = {
        'relative_errors': errors,
        'sysid_seconds': sysid_s,
        'params_within_limits': all(abs(errors[k]) <= v for k, v in LIMITS.items()),
        'ekf_joint_torque_rms_Nm': float(np.sqrt(np.mean(np.square(err)))),
        'mean_electrical_W': float(np.mean(p_el)),
        'mean_unmodelled_W': float(np.mean(p_un)),
        'unmodelled_over_electrical': float(np.mean(p_un) / np.mean(p_el)),
        'folder': str(folder),
    }
    if args.json:
        print(json.dumps(summary))
        return 0
    print(f'sysid on {bag} ({sysid_s:.1f} s wall)')
    print(f'{"param":6s} {"true":>10s} {"identified":>11s} {"error":>8s} {"limit":>6s}')
    for k in PHI_NAMES:
        lim = f'{100 * LIMITS[k]:.0f} %' if k in LIMITS else '-'
        print(
            f'{k:6s} {TRUE_DEVIATION[k]:10.4g} {ident[k]:11.4g} {100 * errors[k]:+7.2f}% {lim:>6s}'
        )
    print(f'EKF joint-torque RMS while hopping: {summary["ekf_joint_torque_rms_Nm"]:.4f} N m')
    print(
        f'mean unmodelled / mean electrical power: {summary["mean_unmodelled_W"]:.3f} W / '
        f'{summary["mean_electrical_W"]:.3f} W = '
        f'{100 * summary["unmodelled_over_electrical"]:+.2f} %'
    )
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
