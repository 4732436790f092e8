"""`jimi sysid BAG [BAG ...] -o params.yaml [--load auto|robot|bench] [--report FILE]`.

Offline identification from bags (rosbags, no DDS), in one of two ways:
- robot (records of the robot: both `actuators/<name>/state` and the `vicon/<body>/pose`
  topics, e.g. a harness excitation and a hopping run): robot_sysid.identify_robot, the
  HypoSEAs loaded by the rigid body and the links' masses and inertias; writes the
  `actuators:` and `links:` YAML;
- bench (one bag of actuators on a bench with a told load, --load-inertia, --load-mgl):
  sysid.identify per actuator, then the EKF with the identified values checks the power
  balance; writes the `actuators:` YAML.
`--load auto` (default) takes robot when every bag has both actuators and Vicon poses.
Both write jimi_description's format, which `params:=` loads into every node.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path
import sys

import numpy as np
from tqdm import tqdm

from jimi_description.errors import DescriptionError
from jimi_description.params import HypoSeaParams, RobotParams, load_robot
from jimi_estimator.bag_io import ActuatorRecord, read_actuator_states
from jimi_estimator.errors import EstimatorError
from jimi_estimator.filters import FilterConfig, HypoSeaFilter, Measurement, StepRecord
from jimi_estimator.report import actuator_yaml, links_yaml, write_report, write_robot_report
from jimi_estimator.robot_record import has_vicon_poses, read_robot_record
from jimi_estimator.robot_sysid import identify_robot
from jimi_estimator.smoother import rts_smooth, trajectory_power_flows
from jimi_estimator.sysid import BenchLoad, SysIdResult, identify

HELP = 'Identify HypoSEA and link parameters from bags: writes a parameter YAML and a report.'
LOADS = ('auto', 'robot', 'bench')


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of `jimi sysid`."""
    parser.add_argument(
        'bags', nargs='+', metavar='BAG', help='bag folder(s) or .mcap file(s) of the records'
    )
    parser.add_argument(
        '--load',
        choices=LOADS,
        default='auto',
        help="the joints' load: the robot's links (bags with Vicon poses) or a told bench load",
    )
    parser.add_argument('-o', '--output', required=True, help='parameter YAML to write')
    parser.add_argument('--actuator', default=None, help='only this actuator (hip, knee)')
    parser.add_argument('--report', default=None, help='Markdown report to write (+ PNG plots)')
    parser.add_argument(
        '--robot', default='as_built', help='prior description (name or YAML path)'
    )
    parser.add_argument(
        '--load-inertia', type=float, default=0.0, help='known bench load inertia [kg m^2]'
    )
    parser.add_argument(
        '--load-mgl', type=float, default=0.0, help='known bench gravity moment m g l [N m]'
    )
    parser.add_argument('--cutoff', type=float, default=30.0, help='smoothing cut-off [Hz]')
    parser.add_argument(
        '--write-unseparated',
        action='store_true',
        help='write the parameters the record does not separate too (default: keep the prior)',
    )
    parser.add_argument('--no-progress', action='store_true', help='no progress bar')


def power_balance(record: ActuatorRecord, params: HypoSeaParams) -> dict[str, float]:
    """Mean electrical and unmodelled power [W] of the EKF (default tuning) over the record.

    The filter estimates tau_ext as a random walk; its error correlates with the joint
    velocity's, which biases tau_ext thetadot_j: see docs/ESTIMATION.md (power balance).
    """
    f = HypoSeaFilter(params, FilterConfig(kind='ekf'))
    steps: list[StepRecord] = []
    f.on_step = steps.append
    electrical, unmodelled = [], []
    for k in range(len(record)):
        est = f.step(
            Measurement(
                float(record.t[k]),
                float(record.motor_current[k]),
                float(record.rotor_angle[k]),
                float(record.spring_deflection[k]),
                float(record.applied_voltage[k]),
            )
        )
        if est.power is not None:
            electrical.append(float(est.power.electrical))
            unmodelled.append(float(est.power.unmodelled))
    xs, _ = rts_smooth(steps)
    t = np.array([s.t for s in steps])
    voltage = np.interp(t, record.t, record.applied_voltage)
    smoothed = trajectory_power_flows(f.model, t, xs, voltage)
    return {
        'electrical': float(np.mean(electrical)),
        'unmodelled': float(np.mean(unmodelled)),
        'rts_electrical': float(np.mean(smoothed.electrical)),
        'rts_unmodelled': float(np.mean(smoothed.unmodelled)),
    }


def run_robot(args: argparse.Namespace, robot: RobotParams) -> None:
    """The robot identification of the module docstring."""
    if args.actuator or args.load_inertia or args.load_mgl:
        raise EstimatorError(
            '--actuator, --load-inertia and --load-mgl are for a bench (--load bench); the '
            'robot identification takes both actuators and the links as the load'
        )
    records = [read_robot_record(bag, robot) for bag in args.bags]
    lags = ', '.join(f'{1e3 * r.vicon_lag:.2f}' for r in records)
    print(f'  Vicon stamps later than the encoders by [ms]: {lags} (removed)')
    result = identify_robot(records, robot, cutoff=args.cutoff)
    source = ', '.join(args.bags)
    results = {
        name: (robot.actuators[name], result.actuator_result(name, robot.actuators[name]))
        for name in result.actuators
    }
    for key, why in result.unseparated.items():
        if key.endswith('.I_j'):
            continue
        owner, param = key.split('.')
        value = (result.actuators.get(owner) or result.links[owner])[param]
        kept = 'written anyway' if args.write_unseparated else 'the prior is kept'
        print(
            f'jimi sysid: warning: {owner}: {param} = {value:.4g} is not determined by these '
            f'records ({why}); {kept}',
            file=sys.stderr,
        )
    text = actuator_yaml(results, source, args.write_unseparated)
    text += links_yaml(result, robot, args.write_unseparated)
    Path(args.output).write_text(text)
    print(f'sysid: wrote {args.output}')
    phases = ', '.join(f'{k} {v:.1f} s' for k, v in result.phases.items())
    print(f'  rigid-body rows: {phases}')
    shifts = ', '.join(
        f'{n} {", ".join(f"{v:.3g}" for v in values)}'
        for n, values in result.voltage_shift.items()
    )
    print(f'  reported voltage timing [samples after the stamp]: {shifts}')
    for owner, values in (*result.actuators.items(), *result.links.items()):
        line = ', '.join(
            f'{k} {v:.4g}' + ('?' if f'{owner}.{k}' in result.unseparated else '')
            for k, v in values.items()
        )
        print(f'  {owner}: {line}')
    if result.unseparated:
        print('  (?: not separated by these records)')
    if args.report:
        write_robot_report(Path(args.report), result, robot, source)
        print(f'sysid: wrote {args.report}')


def run(args: argparse.Namespace) -> int:
    """Run the identification; 0 on success, 1 on an error (printed)."""
    try:
        robot = load_robot(args.robot)
        load_kind = args.load
        if load_kind == 'auto':
            load_kind = 'robot' if all(has_vicon_poses(b) for b in args.bags) else 'bench'
        if load_kind == 'robot':
            run_robot(args, robot)
            return 0
        if len(args.bags) != 1:
            raise EstimatorError(
                f'{len(args.bags)} bags: a bench identification takes one (the robot '
                'identification, --load robot, takes several; it needs their Vicon poses)'
            )
        args.bag = args.bags[0]
        load = BenchLoad(args.load_inertia, args.load_mgl)
        bars: list[tqdm] = []  # created on the first progress call (after the bag opened)

        def progress(done: int, total: int) -> None:
            if args.no_progress:
                return
            if not bars:
                bars.append(tqdm(total=total, unit='msg', desc='reading'))
            bars[0].n = done
            bars[0].refresh()

        records = read_actuator_states(args.bag, args.actuator, progress)
        for bar in bars:
            bar.n = bar.total
            bar.close()
        results: dict[str, tuple[HypoSeaParams, SysIdResult]] = {}
        balance: dict[str, dict[str, float]] = {}
        steps = tqdm(records.items(), desc='identifying', disable=args.no_progress)
        for name, rec in steps:
            if name not in robot.actuators:
                raise EstimatorError(
                    f'actuator {name!r} not in {args.robot}: {sorted(robot.actuators)}'
                )
            prior = robot.actuators[name]
            keep = np.isfinite(rec.rotor_angle + rec.spring_deflection + rec.motor_current)
            keep &= np.isfinite(rec.applied_voltage)
            keep[1:] &= np.diff(rec.t) > 0
            res = identify(
                rec.t[keep],
                rec.rotor_angle[keep],
                rec.spring_deflection[keep],
                rec.motor_current[keep],
                rec.applied_voltage[keep],
                prior,
                load,
                cutoff=args.cutoff,
            )
            results[name] = (prior, res)
            for k, why in res.unseparated.items():
                kept = 'written anyway' if args.write_unseparated else 'the prior is kept'
                print(
                    f'jimi sysid: warning: {name}: {k} = {res.estimates[k]:.4g} is not '
                    f'determined by this record ({why}); {kept}',
                    file=sys.stderr,
                )
            for eq in res.poor_fits():
                print(
                    f'jimi sysid: warning: {name}: the {eq} equation leaves '
                    f'{100 * res.relative_residual[eq]:.0f} % of its largest term unexplained '
                    '(unknown bench load? check --load-inertia / --load-mgl)',
                    file=sys.stderr,
                )
            if args.report:
                balance[name] = power_balance(rec, res.params(prior, args.write_unseparated))
        text = actuator_yaml(results, str(args.bag), args.write_unseparated)
        Path(args.output).write_text(text)
        print(f'sysid: wrote {args.output}')
        for name, (_prior, res) in results.items():
            text = ', '.join(
                f'{k} {v:.4g}' + ('?' if k in res.unseparated else '')
                for k, v in res.estimates.items()
            )
            print(f'  {name}: {text}' + ('  (?: not separated)' if res.unseparated else ''))
        if args.report:
            write_report(Path(args.report), results, str(args.bag), balance)
            print(f'sysid: wrote {args.report}')
    except (EstimatorError, DescriptionError, OSError) as exc:
        print(f'jimi sysid: error: {exc}', file=sys.stderr)
        return 1
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point (`jimi sysid ...` delegates here)."""
    parser = argparse.ArgumentParser(prog='jimi sysid', description=HELP)
    add_arguments(parser)
    return run(parser.parse_args(argv))


if __name__ == '__main__':
    sys.exit(main())
