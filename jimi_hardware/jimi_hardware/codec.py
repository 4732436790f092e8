"""Board codecs: the wire format of the motor-board packets, chosen by name.

The driver and the board emulator speak in the packet dataclasses of protocol.py (Discover,
Announce, SessionStart, SessionAck, Status, Command, Heartbeat, SessionEnd): they are the
contract. How a packet becomes a datagram is a codec's job, so the lab's own boards (the IIT
protocol is not published, SPEC.md section 7) need a codec, not a new driver. A codec is an
object with

- ``name``: str, what the ``codec`` parameter says;
- ``max_packet_size``: int, the largest datagram it writes or reads [bytes];
- ``encode(packet) -> bytes``: one datagram for one packet dataclass;
- ``decode(data) -> packet``: the packet of one datagram, raising only
  ``jimi_driver.errors.DecodeError`` with one of its ``REASONS`` whatever the bytes are (the
  driver counts the reasons per board on diagnostics and goes on).

Codecs are found by name in the entry-point group ``jimi_hardware.board_codecs`` (a package
declares ``my_codec = my_package.module:CODEC`` there, an object or a class taking no
arguments); ``jimi_v1``, the suite's protocol (docs/protocol.md), is always there.
"""

from __future__ import annotations

from importlib import metadata
from typing import Any, Protocol

from jimi_hardware import protocol as proto
from jimi_hardware.errors import ConfigError

ENTRY_POINT_GROUP = 'jimi_hardware.board_codecs'
DEFAULT_CODEC = 'jimi_v1'


class BoardCodec(Protocol):
    """What the driver and the emulator need of a wire format (module docstring)."""

    name: str
    max_packet_size: int

    def encode(self, packet: proto.Packet) -> bytes:
        """One datagram for one packet."""
        ...

    def decode(self, data: bytes | bytearray | memoryview) -> proto.Packet:
        """The packet of one datagram (DecodeError only)."""
        ...


class JimiV1Codec:
    """The suite's own protocol, version 1 (protocol.py, docs/protocol.md)."""

    name = DEFAULT_CODEC
    max_packet_size = proto.MAX_PACKET_SIZE

    @staticmethod
    def encode(packet: proto.Packet) -> bytes:
        """protocol.encode at PROTOCOL_VERSION."""
        return proto.encode(packet)

    @staticmethod
    def decode(data: bytes | bytearray | memoryview) -> proto.Packet:
        """protocol.decode."""
        return proto.decode(data)


JIMI_V1 = JimiV1Codec()


def available() -> list[str]:
    """Names of every codec that can be loaded."""
    names = {ep.name for ep in metadata.entry_points(group=ENTRY_POINT_GROUP)}
    return sorted(names | {DEFAULT_CODEC})


def load_codec(name: str) -> BoardCodec:
    """The codec registered under `name` (ConfigError naming the available ones if none)."""
    found = [ep for ep in metadata.entry_points(group=ENTRY_POINT_GROUP) if ep.name == name]
    if not found:
        if name == DEFAULT_CODEC:  # a source tree without installed metadata
            return JIMI_V1
        raise ConfigError(f'codec = {name!r}: no such board codec; available: {available()}')
    try:
        loaded: Any = found[0].load()
    except (ImportError, AttributeError) as exc:  # an installed plug-in that does not import
        raise ConfigError(f'codec = {name!r}: {found[0].value} does not load: {exc}') from None
    codec = loaded() if isinstance(loaded, type) else loaded
    missing = [attr for attr in ('encode', 'decode') if not callable(getattr(codec, attr, None))]
    size = getattr(codec, 'max_packet_size', None)
    if not isinstance(size, int) or size <= 0:
        missing.append('max_packet_size (a positive int)')
    if missing:
        raise ConfigError(f'codec = {name!r} ({found[0].value}) lacks {", ".join(missing)}')
    return codec
