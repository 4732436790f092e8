"""Numeric time series ``topic/field.sub`` and the selectors that name them (pure, no rclpy).

A selector is ``<topic>/<field path>``: the topic may itself contain slashes
(``actuators/knee/state/rotor_angle``), so it is split against the list of known topics (the
bag's, or the graph's), longest topic first. A field path is dot-separated; list indices are
numbers, written ``.0`` or ``[0]`` (``joint_torque_command/torque.1``,
``actuators/hip/estimate/effort[2]``). Only numeric leaves plot: integers, floats and booleans
(as 0/1); a string or a whole array is refused with the numeric fields that exist nearby.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
import difflib
import re
from typing import Any

import numpy as np
from numpy.typing import NDArray

from jimi_bringup.plotting.errors import UnknownSeriesError

FloatArray = NDArray[np.float64]
Extractor = Callable[[Any], float]
"""Returns one numeric value of a message [unit of the field]; NaN when it has none."""

_NUMERIC = {
    'bool',
    'byte',
    'char',
    'int8',
    'uint8',
    'int16',
    'uint16',
    'int32',
    'uint32',
    'int64',
    'uint64',
    'float32',
    'float64',
}
_INDEX = re.compile(r'\[(\d+)\]')
SEQUENCE_HINT = '<i>'
"""Stands for any index of an unbounded sequence in the field listings (``torque.<i>``)."""


@dataclass(frozen=True)
class Selector:
    """One requested series: the topic (absolute name) and the field path within its message."""

    topic: str
    field: str

    @property
    def name(self) -> str:
        """``topic/field`` as written in CSV headers and legends (topic without leading '/')."""
        return f'{self.topic.lstrip("/")}/{self.field}'


@dataclass(frozen=True)
class Series:
    """A numeric time series: times ``t`` [s, from the common start] and ``values``."""

    name: str
    t: FloatArray
    values: FloatArray

    def __post_init__(self) -> None:
        if self.t.shape != self.values.shape or self.t.ndim != 1:
            raise ValueError(
                f'series {self.name!r}: t {self.t.shape} and values {self.values.shape} differ'
            )

    def __len__(self) -> int:
        return int(self.t.size)


def absolute_topic(topic: str) -> str:
    """'/name' for 'name' or '/name' (topics resolve in the root namespace)."""
    topic = topic.strip()
    return topic if topic.startswith('/') else f'/{topic}'


def normalize_field(field: str) -> str:
    """``effort[2]`` -> ``effort.2``; strips stray dots."""
    return _INDEX.sub(r'.\1', field).strip('.')


def split_selector(text: str, topics: Iterable[str]) -> Selector:
    """Split ``topic/field`` against the known ``topics`` (longest topic that prefixes it).

    UnknownSeriesError lists the closest topics when no known topic prefixes the selector.
    """
    wanted = absolute_topic(text)
    known = sorted({absolute_topic(t) for t in topics}, key=len, reverse=True)
    for topic in known:
        if wanted.startswith(topic + '/') and len(wanted) > len(topic) + 1:
            return Selector(topic, normalize_field(wanted[len(topic) + 1 :]))
    if wanted in known:
        raise UnknownSeriesError(
            f'{text!r} names a topic but no field: write {text.strip("/")}/<field>'
        )
    prefix = wanted.rsplit('/', 1)[0]
    raise UnknownSeriesError(
        f'no topic for {text!r}: the selector must start with a known topic'
        f'{did_you_mean(prefix, sorted(known))}'
    )


def did_you_mean(word: str, choices: Sequence[str], n: int = 4) -> str:
    """`` (did you mean: a, b?)`` listing the closest ``choices``, or ``''``."""
    matches = difflib.get_close_matches(word, list(choices), n=n, cutoff=0.5)
    if not matches:
        last = word.rsplit('/', 1)[-1].rsplit('.', 1)[-1].lower()
        matches = [c for c in choices if last and last in c.lower()][:n]
    return f' (did you mean: {", ".join(matches)}?)' if matches else ''


def numeric_fields(msgtype: str, fielddefs: dict[str, Any]) -> list[str]:
    """Every numeric leaf path of ``msgtype`` from a rosbags typestore's ``fielddefs``.

    Fixed arrays are expanded (``state.0`` .. ``state.3``), unbounded sequences are listed as
    ``name.<i>``. Constants are not fields.
    """
    out: list[str] = []

    def walk(typename: str, prefix: str) -> None:
        for name, desc in fielddefs[typename][1]:
            path = f'{prefix}{name}'
            kind, rest = desc
            kind_name = getattr(kind, 'name', str(kind))
            if kind_name == 'BASE':
                if rest[0] in _NUMERIC:
                    out.append(path)
            elif kind_name == 'NAME':
                walk(rest, path + '.')
            elif kind_name in ('ARRAY', 'SEQUENCE'):
                (inner_kind, inner), size = rest
                inner_name = getattr(inner_kind, 'name', str(inner_kind))
                indices = (
                    [str(i) for i in range(size)]
                    if kind_name == 'ARRAY' and size
                    else [SEQUENCE_HINT]
                )
                for index in indices:
                    if inner_name == 'BASE' and inner[0] in _NUMERIC:
                        out.append(f'{path}.{index}')
                    elif inner_name == 'NAME':
                        walk(inner, f'{path}.{index}.')

    walk(msgtype, '')
    return out


def check_field(selector: Selector, msgtype: str, fielddefs: dict[str, Any]) -> None:
    """UnknownSeriesError (with close matches) unless the field is a numeric leaf of msgtype."""
    fields = numeric_fields(msgtype, fielddefs)
    generic = [
        re.sub(r'\.\d+(?=\.|$)', f'.{SEQUENCE_HINT}', selector.field),
        selector.field,
    ]
    if selector.field in fields or any(g in fields for g in generic):
        return
    listed = [f'{selector.topic.lstrip("/")}/{f}' for f in fields]
    raise UnknownSeriesError(
        f'{selector.topic} ({msgtype}) has no numeric field {selector.field!r}'
        f'{did_you_mean(selector.name, listed)}'
    )


def field_extractor(field: str) -> Extractor:
    """A function reading the numeric leaf ``field`` of a message; NaN if an index is absent."""
    parts: list[str | int] = [
        int(p) if p.isdigit() else p for p in normalize_field(field).split('.')
    ]

    def extract(msg: Any) -> float:
        value = msg
        for part in parts:
            if isinstance(part, int):
                if part >= len(value):
                    return float('nan')  # this message's sequence is shorter
                value = value[part]
            else:
                value = getattr(value, part)
        return float(value)

    return extract


def message_stamp_ns(msg: Any) -> int:
    """``header.stamp`` [ns] of a message, 0 when it has no header (or an unset stamp)."""
    header = getattr(msg, 'header', None)
    stamp = getattr(header, 'stamp', None)
    if stamp is None:
        return 0
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)
