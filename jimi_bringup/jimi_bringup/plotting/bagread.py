"""Reading numeric series out of a rosbag2 bag (MCAP or sqlite3) with rosbags (pure, no rclpy).

One pass over the bag reads every requested topic: each message is deserialized once and
every requested extractor runs on it. Time of a sample: the message's ``header.stamp`` when
every message of that topic carries a non-zero one (the time the data refers to, the node
clock of its publisher: sim time in simulation), otherwise the time the recorder received it
(``time_source='log'`` forces that for every topic). All times are then taken relative to one
common start (the earliest sample read), in seconds.

Nothing is dropped silently: messages that cannot be deserialized are counted per topic
(``Table.undecodable``) and reported by the callers.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
import sys
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray
from rosbags.highlevel import AnyReader, AnyReaderError
from rosbags.serde import SerdeError
from rosbags.typesys.store import Typestore
from tqdm import tqdm

from jimi_bringup.bag.typestore import workspace_typestore
from jimi_bringup.plotting.errors import NotABagError, NothingToPlotError, UnknownSeriesError
from jimi_bringup.plotting.series import (
    Extractor,
    FloatArray,
    Selector,
    Series,
    absolute_topic,
    check_field,
    field_extractor,
    message_stamp_ns,
    numeric_fields,
    split_selector,
)

TimeSource = Literal['header', 'log']
TIME_SOURCES: tuple[TimeSource, ...] = ('header', 'log')
PROGRESS_MIN_MESSAGES = 20_000
"""With ``progress=None`` a bar is shown on a terminal for bags with more messages than this."""


@dataclass
class Table:
    """The columns read from one topic, one row per message."""

    topic: str
    msgtype: str
    stamps_ns: NDArray[np.int64]  # sample times [ns] in the clock named by time_source
    columns: dict[str, FloatArray]
    time_source: TimeSource
    undecodable: int = 0  # messages that could not be deserialized (skipped, counted)
    decimated: int = 0  # messages skipped on purpose by ``max_rate`` (not read)

    def __len__(self) -> int:
        return int(self.stamps_ns.size)

    def t(self, t0_ns: int) -> FloatArray:
        """Sample times [s] relative to ``t0_ns``."""
        return (self.stamps_ns - t0_ns).astype(np.float64) * 1e-9


@dataclass(frozen=True)
class TopicInfo:
    """A topic of the bag: its message type and message count."""

    topic: str
    msgtype: str
    count: int


@dataclass
class Bag:
    """An open bag: its topics and the typestore that describes their types."""

    path: Path
    reader: AnyReader
    fallback: Typestore  # jimi's workspace types, for connections recorded without definitions
    topics: dict[str, TopicInfo] = field(default_factory=dict)

    def fielddefs(self) -> dict[str, Any]:
        """Message definitions of the bag's types (the bag's own, else jimi's fallback)."""
        merged = dict(self.fallback.fielddefs)
        merged.update(self.reader.typestore.fielddefs)
        return merged

    def numeric_fields(self, topic: str) -> list[str]:
        """The numeric field paths of a topic of the bag."""
        return numeric_fields(self.topics[absolute_topic(topic)].msgtype, self.fielddefs())

    def _store_for(self, msgtype: str) -> Typestore:
        if msgtype in self.reader.typestore.fielddefs:
            return self.reader.typestore
        return self.fallback  # a connection recorded without its definition

    def read(
        self,
        requests: Mapping[str, Mapping[str, Extractor]],
        *,
        time_source: TimeSource = 'header',
        progress: bool | None = None,
        max_rate: float | None = None,
        keep_all: Sequence[str] = (),
    ) -> dict[str, Table]:
        """Read ``{topic: {column: extractor}}`` in one pass over the bag.

        Topics absent from the bag are left out of the result (the caller reports them).
        ``max_rate`` [Hz]: read at most one message per 1 / max_rate s of receive time per
        topic (the others are skipped before deserialization and counted in
        ``Table.decimated``), except for the topics of ``keep_all`` (sparse events).
        """
        if time_source not in TIME_SOURCES:
            raise ValueError(f'time_source {time_source!r} is not one of {TIME_SOURCES}')
        if max_rate is not None and not max_rate > 0.0:
            raise ValueError(f'max_rate = {max_rate} Hz: must be > 0')
        gap_ns = 0 if max_rate is None else int(1e9 / max_rate)
        exempt = {absolute_topic(t) for t in keep_all}
        wanted = {absolute_topic(t): cols for t, cols in requests.items()}
        conns = [c for c in self.reader.connections if c.topic in wanted]
        if not conns:
            return {}  # (rosbags reads every connection when given none)
        total = sum(c.msgcount for c in conns)
        rows: dict[str, dict[str, list[float]]] = {t: {k: [] for k in wanted[t]} for t in wanted}
        header_ns: dict[str, list[int]] = {t: [] for t in wanted}
        log_ns: dict[str, list[int]] = {t: [] for t in wanted}
        bad: dict[str, int] = dict.fromkeys(wanted, 0)
        skipped: dict[str, int] = dict.fromkeys(wanted, 0)
        next_ns: dict[str, int] = dict.fromkeys(wanted, -(2**62))
        show = (
            (sys.stderr.isatty() and total > PROGRESS_MIN_MESSAGES)
            if progress is None
            else progress
        )
        bar = tqdm(
            total=total, disable=not show, unit='msg', desc=f'reading {self.path.name}',
            file=sys.stderr, leave=False,
        )  # fmt: skip
        try:
            for conn, stamp, raw in self.reader.messages(connections=conns):
                bar.update()
                if gap_ns and conn.topic not in exempt:
                    if stamp < next_ns[conn.topic]:
                        skipped[conn.topic] += 1
                        continue
                    next_ns[conn.topic] = stamp + gap_ns
                try:
                    msg = self._store_for(conn.msgtype).deserialize_cdr(raw, conn.msgtype)
                except (SerdeError, ValueError, IndexError, KeyError, AssertionError):
                    bad[conn.topic] += 1  # corrupt payload: counted, reported, skipped
                    continue
                columns = rows[conn.topic]
                for key, extract in wanted[conn.topic].items():
                    columns[key].append(extract(msg))
                header_ns[conn.topic].append(message_stamp_ns(msg))
                log_ns[conn.topic].append(int(stamp))
        except (AnyReaderError, OSError, EOFError) as exc:
            raise NotABagError(f'{self.path}: bag is truncated or corrupt: {exc}') from None
        finally:
            bar.close()
        present = {c.topic: c.msgtype for c in conns}
        tables: dict[str, Table] = {}
        for topic, msgtype in present.items():
            headers = np.asarray(header_ns[topic], dtype=np.int64)
            use_header = time_source == 'header' and headers.size and bool(np.all(headers > 0))
            stamps = headers if use_header else np.asarray(log_ns[topic], dtype=np.int64)
            order = np.argsort(stamps, kind='stable')  # header stamps may arrive out of order
            tables[topic] = Table(
                topic=topic,
                msgtype=msgtype,
                stamps_ns=stamps[order],
                columns={
                    k: np.asarray(v, dtype=np.float64)[order] for k, v in rows[topic].items()
                },
                time_source='header' if use_header else 'log',
                undecodable=bad[topic],
                decimated=skipped[topic],
            )
        return tables


def common_start_ns(tables: Mapping[str, Table]) -> int:
    """The earliest sample time over ``tables`` [ns] (0 when they are all empty)."""
    firsts = [int(t.stamps_ns[0]) for t in tables.values() if len(t)]
    return min(firsts) if firsts else 0


@contextmanager
def open_bag(path: str | Path) -> Iterator[Bag]:
    """Open a rosbag2 bag folder (or its metadata.yaml); NotABagError with the reason if not."""
    bag_path = Path(path)
    if bag_path.name == 'metadata.yaml':
        bag_path = bag_path.parent
    if not bag_path.exists():
        raise NotABagError(f'{bag_path}: no such file or folder')
    if not bag_path.is_dir() or not (bag_path / 'metadata.yaml').is_file():
        raise NotABagError(
            f'{bag_path}: not a rosbag2 bag (expected a folder with metadata.yaml and '
            f'.mcap or .db3 files)'
        )
    fallback = workspace_typestore()
    try:
        reader = AnyReader([bag_path], default_typestore=fallback)
        reader.open()
    except (AnyReaderError, OSError, ValueError, KeyError) as exc:
        raise NotABagError(f'{bag_path}: cannot open the bag: {exc}') from None
    try:
        topics: dict[str, TopicInfo] = {}
        for conn in reader.connections:
            old = topics.get(conn.topic)
            count = conn.msgcount + (old.count if old else 0)
            topics[conn.topic] = TopicInfo(conn.topic, conn.msgtype, count)
        yield Bag(bag_path, reader, fallback, topics)
    finally:
        reader.close()


def resolve_selectors(bag: Bag, texts: Sequence[str]) -> list[Selector]:
    """Parse ``topic/field`` texts against the bag; UnknownSeriesError names close matches."""
    if not texts:
        raise NothingToPlotError(
            'no series selected: name some topic/field, e.g. robot_state/knee_angle, or use '
            '--dashboard (--list shows the numeric fields of the bag)'
        )
    defs = bag.fielddefs()
    selectors = []
    for text in texts:
        selector = split_selector(text, bag.topics)
        msgtype = bag.topics[selector.topic].msgtype
        if msgtype not in defs:
            raise UnknownSeriesError(f'{selector.topic}: type {msgtype} is not known to the bag')
        check_field(selector, msgtype, defs)
        if selector not in selectors:  # a series named twice is read (and drawn) once
            selectors.append(selector)
    return selectors


def read_series(
    path: str | Path,
    texts: Sequence[str],
    *,
    time_source: TimeSource = 'header',
    progress: bool | None = None,
    max_rate: float | None = None,
) -> list[Series]:
    """The series named by ``texts`` (``topic/field``) from the bag at ``path``, in order.

    Times are relative to the earliest sample of the selected topics. NothingToPlotError if
    every selected series is empty. ``max_rate`` [Hz]: see ``Bag.read``.
    """
    with open_bag(path) as bag:
        selectors = resolve_selectors(bag, texts)
        requests: dict[str, dict[str, Extractor]] = {}
        for sel in selectors:
            requests.setdefault(sel.topic, {})[sel.field] = field_extractor(sel.field)
        tables = bag.read(requests, time_source=time_source, progress=progress, max_rate=max_rate)
    t0 = common_start_ns(tables)
    series = [
        Series(sel.name, tables[sel.topic].t(t0), tables[sel.topic].columns[sel.field])
        for sel in selectors
    ]
    if not any(len(s) for s in series):
        raise NothingToPlotError(f'the selected series are all empty in {path}')
    return series
