"""Vicon Tracker UDP object stream: pure parser and encoder.

Vicon Tracker ("UDP Object Stream", default port 51001) sends one datagram per frame, all
fields little-endian, no checksum (UDP's own checksum only):

    offset size field
    0      4    FrameNumber   u32
    4      1    ItemsInBlock  u8, number of items that follow
    then ItemsInBlock items, each:
    0      1    ItemID        u8, 0 = object (the only id Tracker sends)
    1      2    ItemDataSize  u16, bytes of item data that follow (72 for an object)
    3      24   ItemName      char[24], NUL-padded (ASCII object name)
    27     8*3  TransX/Y/Z    f64 [mm], object origin in the Vicon world frame
    51     8*3  RotX/Y/Z      f64 [rad], Euler XYZ (intrinsic: R = Rx(rx) Ry(ry) Rz(rz))

Tracker pads datagrams with zeros to its configured buffer size (typically 256, 512 or 1024
bytes); bytes after the last item are ignored. An object Tracker cannot see is sent with an
all-zero pose (it keeps its slot), so `ViconItem.occluded` is true for an exactly all-zero
translation and rotation; such an item must never be used as a pose.

`decode_frame` raises only `jimi_driver.errors.DecodeError`, whatever the input is.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
import struct

from jimi_hardware.errors import DecodeError

DEFAULT_PORT = 51001
"""Vicon Tracker's default UDP object stream port."""
ITEM_OBJECT = 0
"""ItemID of a tracked object."""
NAME_SIZE = 24
OBJECT_DATA_SIZE = NAME_SIZE + 6 * 8  # 72 bytes

_FRAME_HEADER = struct.Struct('<IB')
_ITEM_HEADER = struct.Struct('<BH')
_OBJECT = struct.Struct('<24s6d')


@dataclass(frozen=True, slots=True)
class ViconItem:
    """One object of a Tracker frame, in Tracker's own units and frame."""

    name: str
    translation_mm: tuple[float, float, float]  # [mm], Vicon world frame
    rotation_xyz: tuple[float, float, float]  # Euler XYZ [rad], R = Rx Ry Rz

    @property
    def occluded(self) -> bool:
        """Tracker reports an object it cannot see with an all-zero pose."""
        return not any(self.translation_mm) and not any(self.rotation_xyz)


@dataclass(frozen=True, slots=True)
class ViconFrame:
    """One Tracker datagram."""

    frame_number: int  # u32
    items: tuple[ViconItem, ...]


def encode_frame(frame: ViconFrame, pad_to: int = 0) -> bytes:
    """Serialize a frame as Tracker does, zero-padded to `pad_to` bytes if that is longer.

    Raises ValueError for a name that is not ASCII or longer than 24 bytes, or > 255 items.
    """
    if len(frame.items) > 255:
        raise ValueError(f'{len(frame.items)} items > 255 (ItemsInBlock is a u8)')
    parts = [_FRAME_HEADER.pack(frame.frame_number, len(frame.items))]
    for item in frame.items:
        name = item.name.encode('ascii')
        if len(name) > NAME_SIZE:
            raise ValueError(f'object name {item.name!r} longer than {NAME_SIZE} bytes')
        parts.append(_ITEM_HEADER.pack(ITEM_OBJECT, OBJECT_DATA_SIZE))
        parts.append(_OBJECT.pack(name, *item.translation_mm, *item.rotation_xyz))
    data = b''.join(parts)
    if len(data) < pad_to:
        data += bytes(pad_to - len(data))
    return data


def decode_frame(data: bytes | bytearray | memoryview) -> ViconFrame:
    """Parse one Tracker datagram.

    Items with an unknown ItemID are skipped using their ItemDataSize (forward compatible);
    an object item must carry at least 72 bytes. Non-finite values, non-ASCII names and items
    running past the end of the datagram raise DecodeError.
    """
    n = len(data)
    if n < _FRAME_HEADER.size:
        raise DecodeError(DecodeError.SHORT, f'{n} bytes < {_FRAME_HEADER.size}')
    frame_number, count = _FRAME_HEADER.unpack_from(data, 0)
    offset = _FRAME_HEADER.size
    items: list[ViconItem] = []
    for index in range(count):
        if offset + _ITEM_HEADER.size > n:
            raise DecodeError(DecodeError.LENGTH, f'item {index} header past end ({n} B)')
        item_id, size = _ITEM_HEADER.unpack_from(data, offset)
        offset += _ITEM_HEADER.size
        if offset + size > n:
            raise DecodeError(
                DecodeError.LENGTH, f'item {index} declares {size} B, {n - offset} B left'
            )
        if item_id == ITEM_OBJECT:
            if size < OBJECT_DATA_SIZE:
                raise DecodeError(
                    DecodeError.PAYLOAD, f'object item {index} is {size} B < {OBJECT_DATA_SIZE}'
                )
            raw_name, tx, ty, tz, rx, ry, rz = _OBJECT.unpack_from(data, offset)
            try:
                name = bytes(raw_name).split(b'\0', 1)[0].decode('ascii')
            except UnicodeDecodeError:
                raise DecodeError(
                    DecodeError.PAYLOAD, f'object item {index} name is not ASCII'
                ) from None
            values = (tx, ty, tz, rx, ry, rz)
            if not all(math.isfinite(v) for v in values):
                raise DecodeError(DecodeError.PAYLOAD, f'object {name!r} has non-finite pose')
            items.append(ViconItem(name, (tx, ty, tz), (rx, ry, rz)))
        offset += size
    return ViconFrame(frame_number, tuple(items))
