"""CSV export of series (and the reader that round-trips it).

Layout (the one plotting tools such as PlotJuggler export): a header ``time,<series>,...``,
one row per distinct sample time [s, from the common start], sorted by time; a series
without a sample at that time leaves its cell empty. Series of one topic share their rows.
Values are written with ``repr`` precision, so reading back gives the same float64 values;
NaN is written ``nan`` (a sample that exists but has no value), unlike an empty cell.
"""

from __future__ import annotations

from collections.abc import Sequence
import csv
import math
from pathlib import Path

import numpy as np

from jimi_bringup.plotting.errors import CsvFormatError, NothingToPlotError
from jimi_bringup.plotting.series import Series

TIME_COLUMN = 'time'


def write_csv(series: Sequence[Series], path: str | Path) -> int:
    """Write ``series`` to ``path``; returns the number of data rows."""
    if not series:
        raise NothingToPlotError('no series to write to CSV')
    names = [s.name for s in series]
    if len(set(names)) != len(names):
        raise CsvFormatError(f'duplicate series names in {names}')
    # Row key (time, k): the k-th sample of a series at that time, so that repeated stamps
    # (two messages with one header stamp) keep their own rows instead of colliding.
    keyed: list[list[tuple[float, int]]] = []
    for s in series:
        seen: dict[float, int] = {}
        keys = []
        for time in s.t.tolist():
            k = seen.get(time, 0)
            seen[time] = k + 1
            keys.append((time, k))
        keyed.append(keys)
    order = sorted({key for keys in keyed for key in keys})
    row_of = {key: i for i, key in enumerate(order)}
    cells: list[list[str]] = [[repr(time)] + [''] * len(series) for time, _ in order]
    for col, (s, keys) in enumerate(zip(series, keyed, strict=True), start=1):
        for key, value in zip(keys, s.values.tolist(), strict=True):
            cells[row_of[key]][col] = repr(float(value))
    with Path(path).open('w', newline='') as handle:
        writer = csv.writer(handle)
        writer.writerow([TIME_COLUMN, *names])
        writer.writerows(cells)
    return len(cells)


def read_csv(path: str | Path) -> list[Series]:
    """Read a file written by ``write_csv`` back into series (empty cells dropped)."""
    with Path(path).open(newline='') as handle:
        reader = csv.reader(handle)
        try:
            header = next(reader)
        except StopIteration:
            raise CsvFormatError(f'{path}: empty file') from None
        if not header or header[0] != TIME_COLUMN:
            raise CsvFormatError(f'{path}: first column must be {TIME_COLUMN!r}, got {header[:1]}')
        names = header[1:]
        t: list[list[float]] = [[] for _ in names]
        v: list[list[float]] = [[] for _ in names]
        for line_no, row in enumerate(reader, start=2):
            if len(row) != len(header):
                raise CsvFormatError(
                    f'{path}:{line_no}: {len(row)} cells, the header has {len(header)}'
                )
            try:
                time = float(row[0])
                for i, cell in enumerate(row[1:]):
                    if cell:
                        t[i].append(time)
                        v[i].append(float(cell))
            except ValueError:
                raise CsvFormatError(f'{path}:{line_no}: not a number in {row}') from None
            if math.isnan(time):
                raise CsvFormatError(f'{path}:{line_no}: time is nan')
    return [
        Series(name, np.asarray(ts, dtype=np.float64), np.asarray(vs, dtype=np.float64))
        for name, ts, vs in zip(names, t, v, strict=True)
    ]
