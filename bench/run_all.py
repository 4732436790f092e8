"""Run every benchmark of bench/ one after the other and print one table (or one JSON object).

    python bench/run_all.py [--json] [--only NAME ...] [--quick]

Each bench/<name>.py script (except this one and common.py) must accept --json and print one
JSON object as its last stdout line. With --quick, scripts that accept --quick run shorter.
"""

from __future__ import annotations

import argparse
from datetime import UTC, datetime
import json
from pathlib import Path
import subprocess
import sys
import time

from common import machine

BENCH_DIR = Path(__file__).resolve().parent
NOT_BENCHMARKS = {'common', 'run_all'}


def discover() -> list[Path]:
    """The benchmark scripts, in name order."""
    return sorted(p for p in BENCH_DIR.glob('*.py') if p.stem not in NOT_BENCHMARKS)


def run_one(script: Path, quick: bool, timeout_s: float) -> dict:
    """Run one script with --json; return its object, or an error record."""
    cmd = [sys.executable, str(script), '--json']
    if quick and '--quick' in script.read_text():
        cmd.append('--quick')
    start = time.monotonic()
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s)
    except subprocess.TimeoutExpired:
        return {script.stem: {'error': f'timed out after {timeout_s:.0f} s'}}
    lines = [line for line in proc.stdout.splitlines() if line.startswith('{')]
    if proc.returncode != 0 or not lines:
        tail = (proc.stderr or proc.stdout).strip().splitlines()[-5:]
        return {script.stem: {'error': f'exit {proc.returncode}', 'stderr_tail': tail}}
    result = json.loads(lines[-1])
    if set(result) != {script.stem}:  # a script that prints its figures without its name
        result = {script.stem: result}
    for value in result.values():
        if isinstance(value, dict):
            value['wall_s'] = round(time.monotonic() - start, 1)
            value.setdefault('command', ' '.join(['python', f'bench/{script.name}', *cmd[2:]]))
    return result


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--json', action='store_true', help='print one JSON object')
    parser.add_argument('--only', nargs='*', default=None, help='benchmark names to run')
    parser.add_argument('--quick', action='store_true', help='shorter runs where supported')
    parser.add_argument('--timeout', type=float, default=900.0, help='per benchmark [s]')
    args = parser.parse_args()
    scripts = discover()
    if args.only:
        known = {p.stem for p in scripts}
        unknown = sorted(set(args.only) - known)
        if unknown:
            print(f'unknown benchmark(s) {unknown}; available: {sorted(known)}', file=sys.stderr)
            return 2
        scripts = [p for p in scripts if p.stem in args.only]
    # the results page (jimi bench --page) names the run: date, machine, command
    merged: dict = {
        '_run': {
            'date': datetime.now(UTC).strftime('%Y-%m-%d %H:%M'),
            'machine': machine(),
            'command': ' '.join(['jimi bench', *sys.argv[1:]]),
        }
    }
    failed = False
    for script in scripts:
        if not args.json:
            print(f'running {script.name} ...', file=sys.stderr, flush=True)
        result = run_one(script, args.quick, args.timeout)
        failed |= any(isinstance(v, dict) and 'error' in v for v in result.values())
        merged.update(result)
    if args.json:
        print(json.dumps(merged, indent=1))
    else:
        for name, result in merged.items():
            print(f'== {name}')
            print(json.dumps(result, indent=1))
    return 1 if failed else 0


if __name__ == '__main__':
    sys.exit(main())
