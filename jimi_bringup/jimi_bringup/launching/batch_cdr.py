"""CDR encoding of jimi_msgs/MessageBatch, without building the rclpy message.

A batch carries ~100 serialized messages (tens of kB). Through the rclpy message class each of
its byte and number sequences is converted element by element; the recorder fell behind at
~100 batches a second. Both ends therefore handle the batch as raw CDR (XCDR1 little endian,
what rmw_fastrtps writes and `publish(bytes)` / raw subscriptions carry): `encode` is what the
container's Telemetry publishes, `decode` what `jimi bag record` reads.
`test_bag_telemetry.py` holds both equal to rclpy's own (de)serialization.
"""

from __future__ import annotations

from dataclasses import dataclass
import struct

import numpy as np
from numpy.typing import NDArray

ENCAPSULATION = b'\x00\x01\x00\x00'  # CDR little endian, no options


@dataclass
class Batch:
    """The fields of one jimi_msgs/MessageBatch (arrays as numpy views)."""

    stamp_ns: int  # header.stamp [ns]
    frame_id: str
    sequence: int
    dropped: int
    topics: list[str]
    types: list[str]
    topic_index: NDArray[np.uint16]
    stamps: NDArray[np.int64]  # [ns]
    ends: NDArray[np.uint32]  # [bytes]
    data: memoryview


class _Writer:
    def __init__(self) -> None:
        self.buf = bytearray(ENCAPSULATION)

    def align(self, n: int) -> None:
        pad = (-(len(self.buf) - 4)) % n
        self.buf += b'\x00' * pad

    def u32(self, value: int) -> None:
        self.align(4)
        self.buf += struct.pack('<I', value)

    def i32(self, value: int) -> None:
        self.align(4)
        self.buf += struct.pack('<i', value)

    def string(self, text: str) -> None:
        raw = text.encode()
        self.u32(len(raw) + 1)
        self.buf += raw + b'\x00'

    def array(self, values: NDArray, item: int) -> None:
        self.u32(len(values))
        if len(values):
            self.align(item)
            self.buf += values.tobytes()


def encode(
    stamp_ns: int,
    sequence: int,
    dropped: int,
    topics: list[str],
    types: list[str],
    topic_index: list[int],
    stamps: list[int],
    ends: list[int],
    data: bytes,
    frame_id: str = '',
) -> bytes:
    """The CDR of a MessageBatch with these fields (stamp_ns >= 0)."""
    w = _Writer()
    w.i32(stamp_ns // 1_000_000_000)
    w.u32(stamp_ns % 1_000_000_000)
    w.string(frame_id)
    w.u32(sequence & 0xFFFFFFFF)
    w.u32(dropped & 0xFFFFFFFF)
    for names in (topics, types):
        w.u32(len(names))
        for name in names:
            w.string(name)
    w.array(np.asarray(topic_index, dtype='<u2'), 2)
    w.array(np.asarray(stamps, dtype='<i8'), 8)
    w.array(np.asarray(ends, dtype='<u4'), 4)
    w.u32(len(data))
    w.buf += data
    return bytes(w.buf)


class _Reader:
    def __init__(self, raw: bytes) -> None:
        if raw[:4] != ENCAPSULATION:
            raise ValueError(f'not little-endian CDR: encapsulation {raw[:4]!r}')
        self.raw = memoryview(raw)
        self.pos = 4

    def align(self, n: int) -> None:
        self.pos += (-(self.pos - 4)) % n

    def u32(self) -> int:
        self.align(4)
        (value,) = struct.unpack_from('<I', self.raw, self.pos)
        self.pos += 4
        return int(value)

    def i32(self) -> int:
        self.align(4)
        (value,) = struct.unpack_from('<i', self.raw, self.pos)
        self.pos += 4
        return int(value)

    def string(self) -> str:
        n = self.u32()
        text = bytes(self.raw[self.pos : self.pos + n - 1]).decode()
        self.pos += n
        return text

    def array(self, dtype: str, item: int) -> NDArray:
        n = self.u32()
        if n == 0:
            return np.zeros(0, dtype=dtype)
        self.align(item)
        out = np.frombuffer(self.raw, dtype=dtype, count=n, offset=self.pos)
        self.pos += n * item
        return out


def decode(raw: bytes) -> Batch:
    """The fields of a MessageBatch's CDR (ValueError if it is not one)."""
    r = _Reader(raw)
    try:
        sec, nanosec = r.i32(), r.u32()
        frame_id = r.string()
        sequence, dropped = r.u32(), r.u32()
        topics = [r.string() for _ in range(r.u32())]
        types = [r.string() for _ in range(r.u32())]
        index = r.array('<u2', 2)
        stamps = r.array('<i8', 8)
        ends = r.array('<u4', 4)
        n = r.u32()
        data = r.raw[r.pos : r.pos + n]
    except (struct.error, ValueError, UnicodeDecodeError) as exc:
        raise ValueError(f'MessageBatch CDR is malformed: {exc}') from None
    if len(data) != n or not len(index) == len(stamps) == len(ends):
        raise ValueError('MessageBatch CDR is malformed: truncated or inconsistent lengths')
    if len(ends) and (int(ends[-1]) > n or (index.size and int(index.max()) >= len(topics))):
        raise ValueError('MessageBatch CDR is malformed: offsets beyond the data or topics')
    return Batch(
        stamp_ns=sec * 1_000_000_000 + nanosec,
        frame_id=frame_id,
        sequence=sequence,
        dropped=dropped,
        topics=topics,
        types=types,
        topic_index=index,
        stamps=stamps,
        ends=ends,
        data=data,
    )
