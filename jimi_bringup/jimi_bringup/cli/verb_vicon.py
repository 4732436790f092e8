"""``jimi vicon latency BAG [--write FILE]``: the Vicon stream's latency from a bag.

The frame calibration is the bridge's own service (``/vicon_bridge/calibrate_frame``); this
verb measures the latency offline (jimi_bringup.vicon_latency) from a bag of the moving robot
and writes it where the bridge reads it at start (its ``calibration_file``).
"""

from __future__ import annotations

import argparse

from jimi_bringup.cli.errors import CliError

HELP = 'Vicon calibration: the stream latency from a bag (jimi vicon latency BAG).'
GROUP = 'project'  # the suite's own tool, not a ros2cli verb


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Sub-commands of ``jimi vicon``."""
    sub = parser.add_subparsers(dest='vicon_command', metavar='<command>', required=True)
    p = sub.add_parser(
        'latency', help='latency from joint_states vs vicon/*/pose of a bag (profile vicon)'
    )
    p.add_argument('bag', help='bag folder with joint_states, vicon/*/pose and diagnostics')
    p.add_argument('--write', metavar='FILE', help="write the latency into the bridge's file")
    p.add_argument('--max-lag', type=float, default=0.05, help='search +-S around now [s]')
    p.add_argument('--joints', nargs='+', default=['hip', 'knee'], help='joints to use')
    p.add_argument('--namespace', default='', help='namespace of the robot topics')
    p.add_argument(
        '--recorded-latency',
        type=float,
        default=None,
        help="the bridge's latency during the record [s] (default: its diagnostics)",
    )


def run(args: argparse.Namespace) -> int:
    """Dispatch to the sub-command."""
    return {'latency': _latency}[args.vicon_command](args)


def _latency(args: argparse.Namespace) -> int:
    from jimi_bringup.vicon_latency import measure_latency
    from jimi_hardware.errors import ConfigError
    from jimi_hardware.vicon_calibration import save_calibration

    report = measure_latency(
        args.bag,
        namespace=args.namespace,
        joints=tuple(args.joints),
        max_lag=args.max_lag,
        recorded_latency=args.recorded_latency,
    )
    print(f'{"joint":<6} {"shift ms":>9} {"gain":>6} {"offset rad":>11} {"rms mrad":>9} samples')
    for f in report.fits:
        print(
            f'{f.joint:<6} {f.lag * 1e3:9.2f} {f.gain:6.3f} {f.offset:11.4f} '
            f'{f.rms * 1e3:9.2f} {f.samples}'
        )
    print(
        f'uncompensated {report.lag * 1e3:.2f} ms over the bridge latency '
        f'{report.recorded_latency * 1e3:.2f} ms ({report.recorded_latency_source}): '
        f'latency {report.latency:.5f} s'
    )
    if not 0.0 <= report.latency <= 1.0:
        raise CliError(
            f'latency {report.latency:.5f} s is out of range (allowed [0, 1]): the encoder and '
            "Vicon stamps are not on one clock (check the driver's and the bridge's clocks)"
        )
    if args.write:
        try:
            path = save_calibration(args.write, latency=round(report.latency, 6))
        except (ConfigError, OSError) as exc:
            raise CliError(f'cannot write {args.write}: {exc}') from None
        print(f'written to {path} (vicon_bridge reads it at start: calibration_file)')
    else:
        print(f'use it: vicon_latency:={report.latency:.4f}, or --write FILE')
    return 0
