"""`jimi bench`: run every benchmark of the workspace's bench/ folder (see docs/BENCHMARKS.md)."""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import subprocess
import sys

from jimi_bringup.cli.bench_page import write_page
from jimi_bringup.cli.errors import CliError

HELP = 'run the benchmarks of bench/ and print a table (or --json)'
GROUP = 'project'  # the suite's own tool, not a ros2cli verb


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options forwarded to bench/run_all.py."""
    parser.add_argument('--json', action='store_true', help='one JSON object keyed by benchmark')
    parser.add_argument('--only', nargs='*', metavar='NAME', help='run only these benchmarks')
    parser.add_argument('--quick', action='store_true', help='shorter runs where supported')
    parser.add_argument(
        '--page', metavar='FILE', help='render the results page (docs/BENCHMARKS.md) instead'
    )
    parser.add_argument(
        '--from',
        dest='results',
        nargs='+',
        metavar='JSON',
        help='with --page: `jimi bench --json` outputs, merged (later ones replace the '
        'benchmarks they ran again)',
    )
    parser.add_argument(
        '--merged',
        metavar='JSON',
        help='with --page: also write the merged results here (e.g. docs/benchmarks.json)',
    )


def _bench_dir() -> Path:
    root = os.environ.get('JIMI_WORKSPACE')
    if not root:
        raise CliError('JIMI_WORKSPACE is not set: source env.sh of the workspace first')
    bench = Path(root) / 'bench'
    if not (bench / 'run_all.py').exists():
        raise CliError(f'no benchmarks found: {bench}/run_all.py does not exist')
    return bench


def run(args: argparse.Namespace) -> int:
    """Run bench/run_all.py with the same interpreter and return its exit code.

    With --page, render the results page from --from instead (no benchmark runs).
    """
    if args.page:
        if not args.results:
            raise CliError('--page needs --from RESULTS.json (the output of jimi bench --json)')
        print(f'wrote {write_page(args.results, args.page, args.merged)}')
        return 0
    cmd = [sys.executable, str(_bench_dir() / 'run_all.py')]
    if args.json:
        cmd.append('--json')
    if args.quick:
        cmd.append('--quick')
    if args.only:
        cmd += ['--only', *args.only]
    return subprocess.call(cmd)
