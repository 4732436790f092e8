"""Drawing: the dashboard grid and plain series plots, with matplotlib's Agg canvas (pure).

Figures are built as ``matplotlib.figure.Figure`` objects (no pyplot, no global backend state),
so rendering works without a display and from any thread.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from matplotlib.axes import Axes
from matplotlib.figure import Figure
import numpy as np

from jimi_bringup.plotting.errors import NothingToPlotError
from jimi_bringup.plotting.panels import COLUMNS, ROWS, Dashboard, Panel
from jimi_bringup.plotting.series import Series

MAX_POINTS = 8_000
"""Lines longer than this are decimated for drawing (the data behind stays whole)."""


def _decimate(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    step = max(1, int(np.ceil(x.size / MAX_POINTS)))
    return x[::step], y[::step]


def draw_panel(ax: Axes, panel: Panel) -> None:
    """Draw one panel into ``ax``; an empty one says 'no data: <topics>'."""
    ax.set_title(panel.title, fontsize=9)
    ax.set_xlabel(panel.xlabel, fontsize=7)
    ax.set_ylabel(panel.ylabel, fontsize=7)
    ax.tick_params(labelsize=6)
    ax.grid(True, alpha=0.3)
    for trace in panel.traces:
        x, y = _decimate(trace.x, trace.y + trace.offset)
        if trace.style == 'points':
            ax.plot(x, y, '.', markersize=1.5, alpha=0.5, label=trace.display_label)
        elif trace.style == 'outline':
            ax.plot(x, y, '--', color='0.3', linewidth=0.8, label=trace.display_label)
        else:
            ax.plot(x, y, linewidth=0.8, label=trace.display_label)
    if panel.empty:
        ax.text(
            0.5, 0.5, 'no data: ' + ', '.join(panel.missing), transform=ax.transAxes,
            ha='center', va='center', fontsize=8, color='tab:red', wrap=True,
        )  # fmt: skip
    elif panel.missing:
        ax.text(
            0.01, 0.01, 'no data: ' + ', '.join(panel.missing), transform=ax.transAxes,
            ha='left', va='bottom', fontsize=5, color='tab:red',
        )  # fmt: skip
    if panel.traces:
        ax.legend(fontsize=5, loc='upper right', markerscale=4, framealpha=0.6)


def dashboard_figure(dashboard: Dashboard | Sequence[Panel]) -> Figure:
    """The 4 x 4 grid of the thesis' Fig 3.8 (columns: motion, rotor, energy, torque)."""
    panels = dashboard.panels if isinstance(dashboard, Dashboard) else list(dashboard)
    fig = Figure(figsize=(22, 15), dpi=100, layout='constrained')
    grid = fig.subplots(ROWS, COLUMNS, squeeze=False)
    for p in panels:
        if not (0 <= p.row < ROWS and 0 <= p.column < COLUMNS):
            raise ValueError(f'panel {p.key!r} at ({p.row}, {p.column}) is outside the grid')
        draw_panel(grid[p.row][p.column], p)
    if isinstance(dashboard, Dashboard):
        fig.suptitle(f'{dashboard.bag}  (robot: {dashboard.robot})', fontsize=10)
    return fig


def render_dashboard(dashboard: Dashboard | Sequence[Panel], path_png: str | Path) -> Path:
    """Write the dashboard to ``path_png`` (PNG); returns the path."""
    path = Path(path_png)
    dashboard_figure(dashboard).savefig(path, format='png')
    return path


def series_figure(series: Sequence[Series], *, subplots: bool = False, title: str = '') -> Figure:
    """Series over time: one axes for all, or one per series (``subplots``)."""
    if not series or not any(len(s) for s in series):
        raise NothingToPlotError('nothing to plot: every selected series is empty')
    rows = len(series) if subplots else 1
    fig = Figure(figsize=(10, max(3.0, 2.2 * rows)), dpi=100, layout='constrained')
    axes = fig.subplots(rows, 1, squeeze=False, sharex=True)
    for i, s in enumerate(series):
        ax = axes[i if subplots else 0][0]
        x, y = _decimate(s.t, s.values)
        ax.plot(x, y, linewidth=0.9, label=f'{s.name} ({len(s)})')
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc='upper right')
    axes[-1][0].set_xlabel('t [s]')
    if title:
        fig.suptitle(title, fontsize=10)
    return fig


def render_series(
    series: Sequence[Series], path_png: str | Path, *, subplots: bool = False, title: str = ''
) -> Path:
    """Write a plot of ``series`` to ``path_png``; returns the path."""
    path = Path(path_png)
    series_figure(series, subplots=subplots, title=title).savefig(path, format='png')
    return path
