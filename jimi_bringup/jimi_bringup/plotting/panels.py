"""The dashboard's value types: traces, panels and the dashboard they make up (pure data)."""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import Any, Literal

from jimi_bringup.plotting.physics import FloatArray
from jimi_bringup.plotting.series import Series

COLUMNS = 4
ROWS = 4
TIME_LABEL = 't [s]'


TraceStyle = Literal['line', 'points', 'outline']


@dataclass
class Trace:
    """One curve of a panel: y over x, drawn as a line, as points, or as a model outline."""

    label: str
    x: FloatArray
    y: FloatArray
    style: TraceStyle = 'line'
    offset: float = 0.0  # added to y when drawn only (the thesis shifts V and E by -60 J) [J]

    @property
    def display_label(self) -> str:
        """The legend entry, naming a display offset."""
        if self.offset == 0.0:
            return self.label
        return f'{self.label} {"+" if self.offset > 0 else "-"} {abs(self.offset):g} J'


@dataclass
class Panel:
    """One axes of the dashboard and the data behind it."""

    key: str
    column: int  # 0..3, the thesis' columns
    row: int  # 0..3, top to bottom
    title: str
    xlabel: str
    ylabel: str
    traces: list[Trace] = field(default_factory=list)
    missing: list[str] = field(default_factory=list)  # source topics absent from the bag

    @property
    def empty(self) -> bool:
        """No measured data (a model outline alone does not count)."""
        return not any(t.style != 'outline' and t.x.size for t in self.traces)

    def trace(self, label: str) -> Trace:
        """The trace with that label (KeyError names the labels there are)."""
        for t in self.traces:
            if t.label == label:
                return t
        raise KeyError(f'panel {self.key!r} has no trace {label!r}: {self.labels()}')

    def labels(self) -> list[str]:
        """Labels of the traces, in drawing order."""
        return [t.label for t in self.traces]


@dataclass
class Dashboard:
    """Every panel plus what was read and what was missing."""

    bag: str
    robot: str
    panels: list[Panel]
    sources: dict[str, str]  # role ('robot_state', 'knee', ...) -> topic used
    missing: list[str]  # absent topics, sorted
    messages: dict[str, int]  # messages read per topic
    undecodable: dict[str, int]  # messages that could not be deserialized, per topic
    decimated: dict[str, int]  # messages skipped on purpose (``max_rate``), per topic
    time_source: dict[str, str]  # per topic: 'header' or 'log'
    stats: dict[str, float]  # diamond fractions, energy figures (see ``summary``)

    def panel(self, key: str) -> Panel:
        """The panel with that key."""
        for p in self.panels:
            if p.key == key:
                return p
        raise KeyError(f'no panel {key!r}: {[p.key for p in self.panels]}')

    def time_series(self) -> list[Series]:
        """Every data trace of the time panels as a series ``<panel>/<label>``, for CSV export.

        Values as computed (no display offsets); the x-y panels of column 4 are left out.
        """
        return [
            Series(f'{p.key}/{t.label}', t.x, t.y)
            for p in self.panels
            if p.xlabel == TIME_LABEL
            for t in p.traces
            if t.style == 'line'
        ]

    def summary(self) -> dict[str, Any]:
        """A JSON-able summary: panels (empty ones named with their missing topics), stats."""
        return {
            'bag': self.bag,
            'robot': self.robot,
            'panels': len(self.panels),
            'empty_panels': {p.key: p.missing for p in self.panels if p.empty},
            'missing_topics': self.missing,
            'sources': self.sources,
            'messages': self.messages,
            'undecodable': self.undecodable,
            'decimated': self.decimated,
            'time_source': self.time_source,
            'stats': {k: (None if math.isnan(v) else v) for k, v in self.stats.items()},
        }
