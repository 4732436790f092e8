"""Helpers shared by the benchmark scripts: percentiles, tables, JSON output, machine info."""

from __future__ import annotations

from collections.abc import Sequence
import json
import os
from pathlib import Path
import platform
import sys
from typing import Any

import numpy as np


def summarize(samples_s: Sequence[float]) -> dict[str, float]:
    """p50/p99/max/mean of a list of durations given in seconds, reported in microseconds."""
    a = np.asarray(samples_s, dtype=float) * 1e6
    if a.size == 0:
        return {'n': 0, 'p50_us': float('nan'), 'p99_us': float('nan'), 'max_us': float('nan')}
    return {
        'n': int(a.size),
        'p50_us': float(np.percentile(a, 50)),
        'p99_us': float(np.percentile(a, 99)),
        'max_us': float(a.max()),
        'mean_us': float(a.mean()),
    }


CLOCK_TICKS = os.sysconf('SC_CLK_TCK')  # /proc/<pid>/stat CPU times are in these [1/s]


def cpu_seconds(pid: int) -> float:
    """utime + stime of a process so far [s] (/proc/<pid>/stat fields 14, 15)."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLOCK_TICKS


def machine() -> dict[str, Any]:
    """What the figures were measured on."""
    return {
        'cpu_count': os.cpu_count(),
        'machine': platform.machine(),
        'python': sys.version.split()[0],
        'processor': _cpu_model(),
    }


def _cpu_model() -> str:
    try:
        with open('/proc/cpuinfo') as f:
            for line in f:
                if line.startswith('model name'):
                    return line.split(':', 1)[1].strip()
    except OSError:
        return 'unknown'
    return 'unknown'


def emit(name: str, result: dict[str, Any], as_json: bool) -> None:
    """Print a result as a table, or as one JSON object on one line when as_json."""
    if as_json:
        print(json.dumps({name: result}))
        return
    print(f'== {name}')
    for key, value in result.items():
        if isinstance(value, dict):
            inner = ', '.join(
                f'{k}={v:.1f}' if isinstance(v, float) else f'{k}={v}' for k, v in value.items()
            )
            print(f'  {key:<28} {inner}')
        else:
            print(
                f'  {key:<28} {value:.4g}' if isinstance(value, float) else f'  {key:<28} {value}'
            )
