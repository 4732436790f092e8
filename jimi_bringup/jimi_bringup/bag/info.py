"""``bag_info``: what ``ros2 bag info`` shows, read with rosbags; corrupt bags are refused."""

from __future__ import annotations

from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
import struct

from rosbags.rosbag2 import Reader, ReaderError

from jimi_bringup.cli.errors import NotABagError


@dataclass(frozen=True)
class TopicInfo:
    """One topic of a bag."""

    topic: str
    msgtype: str
    count: int
    serialization_format: str


@dataclass(frozen=True)
class BagInfo:
    """The summary of a bag."""

    path: Path
    files: list[str]
    size: int  # bytes, all files of the bag folder
    storage: str
    ros_distro: str
    start_ns: int  # first message receive time [ns since epoch]
    end_ns: int  # last message receive time [ns since epoch]
    message_count: int
    topics: list[TopicInfo]

    @property
    def duration(self) -> float:
        """End - start [s] (0 for an empty bag)."""
        return max(0, self.end_ns - self.start_ns) * 1e-9

    def format(self) -> str:
        """Text like ``ros2 bag info``."""

        def stamp(ns: int) -> str:
            dt = datetime.fromtimestamp(ns // 1_000_000_000, tz=UTC)
            sub = ns % 1_000_000_000
            return f'{dt:%b %d %Y %H:%M:%S}.{sub:09d} ({ns // 1_000_000_000}.{sub:09d})'

        lines = [
            f'Files:             {", ".join(self.files)}',
            f'Bag size:          {_human(self.size)}',
            f'Storage id:        {self.storage}',
            f'ROS Distro:        {self.ros_distro}',
            f'Duration:          {self.duration:.9f}s',
            f'Start:             {stamp(self.start_ns) if self.message_count else "-"}',
            f'End:               {stamp(self.end_ns) if self.message_count else "-"}',
            f'Messages:          {self.message_count}',
            f'Topic information: {"" if self.topics else "(none)"}',
        ]
        width = max([len(t.topic) for t in self.topics] + [1])
        type_width = max([len(t.msgtype) for t in self.topics] + [1])
        for t in self.topics:
            lines.append(
                f'  Topic: {t.topic:<{width}} | Type: {t.msgtype:<{type_width}} | '
                f'Count: {t.count} | Serialization Format: {t.serialization_format}'
            )
        return '\n'.join(lines)


def _human(size: int) -> str:
    value = float(size)
    for unit in ('B', 'KiB', 'MiB', 'GiB'):
        if value < 1024.0 or unit == 'GiB':
            return f'{value:.1f} {unit}' if unit != 'B' else f'{size} B'
        value /= 1024.0
    return f'{size} B'  # pragma: no cover


def open_reader(path: str | Path) -> Reader:
    """An open rosbags Reader; NotABagError (no traceback) for anything that is not a bag."""
    path = Path(path)
    if not path.exists():
        raise NotABagError(f'{str(path)!r} does not exist')
    if not path.is_dir() or not (path / 'metadata.yaml').is_file():
        raise NotABagError(
            f'{str(path)!r} is not a rosbag2 bag: no metadata.yaml (a recording that was '
            'killed before closing has none)'
        )
    try:
        reader = Reader(path)
        reader.open()
    except (ReaderError, OSError, KeyError, ValueError, TypeError, struct.error) as exc:
        raise NotABagError(
            f'{str(path)!r} is not a readable bag (corrupt or truncated?): {exc}'
        ) from None
    return reader


def bag_info(path: str | Path) -> BagInfo:
    """Read the summary of the bag at ``path``."""
    reader = open_reader(path)
    try:
        topics = [
            TopicInfo(
                conn.topic,
                conn.msgtype,
                conn.msgcount,
                getattr(conn.ext, 'serialization_format', 'cdr'),
            )
            for conn in reader.connections
        ]
        count = reader.message_count
        start = reader.start_time if count else 0
        end = reader.end_time if count else 0
        distro = reader.ros_distro or ''
    finally:
        reader.close()
    root = Path(path)
    files = sorted(p.name for p in root.iterdir() if p.suffix in ('.mcap', '.db3'))
    storage = 'mcap' if any(f.endswith('.mcap') for f in files) else 'sqlite3'
    size = sum(p.stat().st_size for p in root.iterdir() if p.is_file())
    return BagInfo(root, files, size, storage, distro, start, end, count, topics)
