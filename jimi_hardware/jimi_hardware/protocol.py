"""JIMI motor-board UDP protocol, version 1: pure encode/decode (spec: docs/protocol.md).

The IIT boards' protocol is not published (SPEC.md section 7), so the suite defines this one and
keeps it replaceable: the driver and the emulators only call `encode` / `decode` and the packet
dataclasses below.

Every datagram is one packet, little-endian:

    offset size field
    0      2    magic        0x4D4A ('JM' on the wire)
    2      1    version      PROTOCOL_VERSION
    3      1    type         PacketType
    4      2    board_id     id of the board the packet is from / addressed to
    6      2    length       payload length [bytes]
    8      n    payload      per type (see the struct formats below)
    8+n    4    crc32        CRC-32 (zlib / IEEE 802.3) of bytes [0, 8+n)

`decode` raises only `DecodeError` (with a `reason`), whatever the input bytes are.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
import enum
import math
import struct
import zlib

from jimi_hardware.errors import DecodeError

MAGIC = 0x4D4A
"""First two bytes of every packet (little-endian u16; 'JM' on the wire)."""
PROTOCOL_VERSION = 1
"""The protocol version this codec speaks; packets of any other version are refused."""

DEFAULT_BOARD_PORT = 47001
"""UDP port the boards listen on for discovery, session and command packets."""
DEFAULT_HOST_PORT = 47000
"""UDP port the driver listens on (status, announce, acks) by default."""
STATUS_RATE_HZ = 1000
"""Nominal status rate of a board [Hz] (thesis 6.4.6: packets at 1 kHz)."""

_HEADER = struct.Struct('<HBBHH')
HEADER_SIZE = _HEADER.size  # 8
CRC_SIZE = 4
MAX_PACKET_SIZE = 512
"""No valid packet is longer; receivers read datagrams of up to this many bytes."""


class PacketType(enum.IntEnum):
    """Packet types; the direction is host -> board (H>B) or board -> host (B>H)."""

    DISCOVER = 1  # H>B, broadcast or unicast: who is there?
    ANNOUNCE = 2  # B>H: board id, firmware/protocol version, encoder resolution
    SESSION_START = 3  # H>B: open a session with the board's configuration
    SESSION_ACK = 4  # B>H: session accepted / refused
    STATUS = 5  # B>H, 1 kHz while a session is open
    COMMAND = 6  # H>B: mode, setpoint, limits
    HEARTBEAT = 7  # both ways: keep a session alive when nothing else flows
    SESSION_END = 8  # H>B: close the session; the board goes to zero duty


class Mode(enum.IntEnum):
    """Command modes; the numbers equal jimi_msgs/ActuatorCommand MODE_*."""

    DISABLED = 0  # output stage off: zero duty
    DUTY = 1  # setpoint: PWM duty in [-1, 1]
    VOLTAGE = 2  # setpoint: motor voltage [V]
    CURRENT = 3  # setpoint: motor current [A]


class Fault(enum.IntFlag):
    """Fault bits of STATUS.fault_flags; the values equal jimi_msgs/ActuatorState FAULT_*."""

    NONE = 0
    OVERCURRENT = 1
    OVERVOLTAGE = 2
    UNDERVOLTAGE = 4
    OVERTEMPERATURE = 8
    ENCODER = 16
    COMMAND_TIMEOUT = 32
    JOINT_LIMIT = 64
    ESTOP = 128
    DISARMED = 256
    COMMS = 512
    LIMIT = 1024


class AckStatus(enum.IntEnum):
    """SESSION_ACK result codes."""

    OK = 0
    BAD_CONFIG = 1  # a limit in SESSION_START is outside the board's hardware range
    BUSY = 2  # another host holds a session
    WRONG_BOARD = 3  # SESSION_START addressed to another board id


STATUS_FLAG_ARMED = 0x01
"""STATUS.flags bit: the output stage is enabled."""


@dataclass(frozen=True, slots=True)
class Discover:
    """H>B discovery request; boards answer with an `Announce` echoing the nonce."""

    nonce: int  # u32, chosen by the host to match answers to requests
    board_id: int = 0xFFFF  # 0xFFFF = any board


@dataclass(frozen=True, slots=True)
class Announce:
    """B>H answer to `Discover`."""

    board_id: int  # u16, unique per board
    firmware: tuple[int, int, int]  # (major, minor, patch), u8 each
    protocol_version: int  # u8, highest protocol version the firmware speaks
    rotor_counts_per_rev: int  # u32, rotor encoder resolution [counts/rev]
    hypo_counts_per_rev: int  # u32, hypocycloid encoder resolution [counts/rev]
    max_status_rate_hz: int  # u16 [Hz]
    nonce: int  # u32, the request's nonce


@dataclass(frozen=True, slots=True)
class SessionStart:
    """H>B: open a session; the board applies these settings until SESSION_END or timeout."""

    board_id: int  # u16, must equal the receiving board's id
    session_id: int  # u32, nonzero, chosen by the host; echoed in every STATUS
    status_rate_hz: int  # u16 [Hz], 1..max_status_rate_hz
    command_timeout_ms: int  # u16 [ms]: board-side watchdog, zero duty after this silence
    max_current: float  # f32 [A] board current limit
    max_duty: float  # f32 in [0, 1]
    max_voltage: float  # f32 [V] motor voltage limit
    overvoltage: float  # f32 [V] bus voltage that trips FAULT_OVERVOLTAGE on the board
    session_timeout_ms: int  # u16 [ms]: board closes the session after this host silence


@dataclass(frozen=True, slots=True)
class SessionAck:
    """B>H answer to `SessionStart`."""

    board_id: int
    session_id: int  # u32, echo
    status: int  # AckStatus


@dataclass(frozen=True, slots=True)
class Status:
    """B>H status sample, STATUS_RATE_HZ while a session is open."""

    board_id: int
    session_id: int  # u32
    sequence: int  # u32, +1 per status packet, wraps at 2^32
    board_time_us: int  # u64, board clock at sampling [us]
    rotor_count: int  # i32, raw rotor encoder count (multi-turn, incremental)
    hypo_count: int  # i32, raw hypocycloid encoder count (multi-turn, incremental)
    motor_current: float  # f32 [A]
    bus_voltage: float  # f32 [V]
    applied_duty: float  # f32 in [-1, 1]
    rotor_velocity: float  # f32 [rad/s] from the board, NaN if not measured
    mode: int  # u8, Mode being executed
    flags: int  # u8, STATUS_FLAG_*
    fault_flags: int  # u32, Fault bits raised by the board
    last_command_sequence: int  # u32, sequence of the last COMMAND applied (0 = none)

    @property
    def armed(self) -> bool:
        """The output stage is enabled."""
        return bool(self.flags & STATUS_FLAG_ARMED)


@dataclass(frozen=True, slots=True)
class Command:
    """H>B command; the board applies the tighter of these limits and the session's."""

    board_id: int
    session_id: int  # u32
    sequence: int  # u32, +1 per command
    mode: int  # u8, Mode
    setpoint: float  # f32, unit per mode (duty [-], voltage [V], current [A])
    max_current: float  # f32 [A]
    max_duty: float  # f32 in [0, 1]
    max_voltage: float  # f32 [V]
    status_sequence: int = 0  # u32, sequence of the STATUS this command answers (0 = none)


@dataclass(frozen=True, slots=True)
class Heartbeat:
    """Both directions: liveness when no other traffic flows."""

    board_id: int
    session_id: int  # u32 (0 when no session)
    sequence: int  # u32
    sender_time_us: int  # u64, sender clock [us]


@dataclass(frozen=True, slots=True)
class SessionEnd:
    """H>B: close the session; the board drops to zero duty and stops streaming."""

    board_id: int
    session_id: int  # u32


Packet = (
    Discover | Announce | SessionStart | SessionAck | Status | Command | Heartbeat | SessionEnd
)

_DISCOVER = struct.Struct('<I')
_ANNOUNCE = struct.Struct('<BBBBIIHI')
_SESSION_START = struct.Struct('<IHHffffH')
_SESSION_ACK = struct.Struct('<IB')
_STATUS = struct.Struct('<IIQiiffffBBII')
_COMMAND = struct.Struct('<IIBffffI')
_HEARTBEAT = struct.Struct('<IIQ')
_SESSION_END = struct.Struct('<I')

PAYLOAD_SIZES = {
    PacketType.DISCOVER: _DISCOVER.size,
    PacketType.ANNOUNCE: _ANNOUNCE.size,
    PacketType.SESSION_START: _SESSION_START.size,
    PacketType.SESSION_ACK: _SESSION_ACK.size,
    PacketType.STATUS: _STATUS.size,
    PacketType.COMMAND: _COMMAND.size,
    PacketType.HEARTBEAT: _HEARTBEAT.size,
    PacketType.SESSION_END: _SESSION_END.size,
}
"""Payload size [bytes] of each packet type (version 1 payloads are fixed-size)."""

_MAX_MODE = max(Mode)
_HEADER_STATUS = struct.Struct('<HBBHH' + _STATUS.format[1:])


def _frame(ptype: PacketType, board_id: int, payload: bytes, version: int) -> bytes:
    head = _HEADER.pack(MAGIC, version, int(ptype), board_id, len(payload))
    body = head + payload
    return body + (zlib.crc32(body) & 0xFFFFFFFF).to_bytes(4, 'little')


def packet_type(packet: Packet) -> PacketType:
    """The PacketType of a packet dataclass."""
    return _TYPE_OF[type(packet)]


def encode(packet: Packet, version: int = PROTOCOL_VERSION) -> bytes:
    """Serialize a packet into one datagram (header, payload, CRC-32).

    `version` is only for tests and emulators that must produce a foreign-version packet.
    Raises `struct.error` / `OverflowError` when a field does not fit its wire type (a
    programming error of the sender, never of the receiver).
    """
    match packet:
        case Status():
            p = packet
            body = _HEADER_STATUS.pack(
                MAGIC,
                version,
                PacketType.STATUS,
                p.board_id,
                _STATUS.size,
                p.session_id,
                p.sequence,
                p.board_time_us,
                p.rotor_count,
                p.hypo_count,
                p.motor_current,
                p.bus_voltage,
                p.applied_duty,
                p.rotor_velocity,
                p.mode,
                p.flags,
                p.fault_flags,
                p.last_command_sequence,
            )
            return body + (zlib.crc32(body) & 0xFFFFFFFF).to_bytes(4, 'little')
        case Command():
            payload = _COMMAND.pack(
                packet.session_id,
                packet.sequence,
                packet.mode,
                packet.setpoint,
                packet.max_current,
                packet.max_duty,
                packet.max_voltage,
                packet.status_sequence,
            )
            return _frame(PacketType.COMMAND, packet.board_id, payload, version)
        case Discover():
            return _frame(
                PacketType.DISCOVER, packet.board_id, _DISCOVER.pack(packet.nonce), version
            )
        case Announce():
            major, minor, patch = packet.firmware
            payload = _ANNOUNCE.pack(
                major,
                minor,
                patch,
                packet.protocol_version,
                packet.rotor_counts_per_rev,
                packet.hypo_counts_per_rev,
                packet.max_status_rate_hz,
                packet.nonce,
            )
            return _frame(PacketType.ANNOUNCE, packet.board_id, payload, version)
        case SessionStart():
            payload = _SESSION_START.pack(
                packet.session_id,
                packet.status_rate_hz,
                packet.command_timeout_ms,
                packet.max_current,
                packet.max_duty,
                packet.max_voltage,
                packet.overvoltage,
                packet.session_timeout_ms,
            )
            return _frame(PacketType.SESSION_START, packet.board_id, payload, version)
        case SessionAck():
            payload = _SESSION_ACK.pack(packet.session_id, packet.status)
            return _frame(PacketType.SESSION_ACK, packet.board_id, payload, version)
        case Heartbeat():
            payload = _HEARTBEAT.pack(packet.session_id, packet.sequence, packet.sender_time_us)
            return _frame(PacketType.HEARTBEAT, packet.board_id, payload, version)
        case SessionEnd():
            payload = _SESSION_END.pack(packet.session_id)
            return _frame(PacketType.SESSION_END, packet.board_id, payload, version)
    raise TypeError(f'not a protocol packet: {type(packet).__name__}')


def _finite(name: str, *values: float) -> None:
    for v in values:
        if not math.isfinite(v):
            raise DecodeError(DecodeError.PAYLOAD, f'{name} is not finite ({v})')


def decode(data: bytes | bytearray | memoryview) -> Packet:
    """Parse one datagram into its packet dataclass.

    Checks, in this order: size >= header + CRC ('short'), magic ('magic'), version
    ('version'), declared length vs datagram size ('length'), CRC-32 ('crc'), known type
    ('type'), payload size and field validity ('payload'). Raises only `DecodeError`.
    """
    n = len(data)
    if n < HEADER_SIZE + CRC_SIZE:
        raise DecodeError(DecodeError.SHORT, f'{n} bytes < {HEADER_SIZE + CRC_SIZE}')
    magic, version, ptype, board_id, length = _HEADER.unpack_from(data, 0)
    if magic != MAGIC:
        raise DecodeError(DecodeError.MAGIC, f'magic 0x{magic:04x} != 0x{MAGIC:04x}')
    if version != PROTOCOL_VERSION:
        raise DecodeError(DecodeError.VERSION, f'version {version} != {PROTOCOL_VERSION}')
    if HEADER_SIZE + length + CRC_SIZE != n:
        raise DecodeError(DecodeError.LENGTH, f'declared payload {length} B, datagram {n} B')
    end = HEADER_SIZE + length
    crc = int.from_bytes(bytes(data[end:]), 'little')
    if zlib.crc32(bytes(data[:end])) & 0xFFFFFFFF != crc:
        raise DecodeError(DecodeError.CRC, f'CRC-32 mismatch (got 0x{crc:08x})')
    try:
        kind = PacketType(ptype)
    except ValueError:
        raise DecodeError(DecodeError.TYPE, f'unknown packet type {ptype}') from None
    if length != PAYLOAD_SIZES[kind]:
        raise DecodeError(
            DecodeError.PAYLOAD,
            f'{kind.name} payload is {PAYLOAD_SIZES[kind]} B, got {length} B',
        )
    return _DECODERS[kind](board_id, data)


def _dec_status(board_id: int, data: bytes | bytearray | memoryview) -> Status:
    f = _STATUS.unpack_from(data, HEADER_SIZE)
    # rotor_velocity may be NaN by contract ("not measured"); the other floats must be finite.
    _finite('STATUS current/voltage/duty', f[5], f[6], f[7])
    if math.isinf(f[8]):
        raise DecodeError(DecodeError.PAYLOAD, f'STATUS rotor_velocity is infinite ({f[8]})')
    if f[9] > _MAX_MODE:
        raise DecodeError(DecodeError.PAYLOAD, f'STATUS mode {f[9]} unknown')
    return Status(board_id, *f)


def _dec_command(board_id: int, data: bytes | bytearray | memoryview) -> Command:
    f = _COMMAND.unpack_from(data, HEADER_SIZE)
    if f[2] > _MAX_MODE:
        raise DecodeError(DecodeError.PAYLOAD, f'COMMAND mode {f[2]} unknown')
    _finite('COMMAND setpoint/limits', *f[3:7])
    return Command(board_id, *f)


def _dec_discover(board_id: int, data: bytes | bytearray | memoryview) -> Discover:
    (nonce,) = _DISCOVER.unpack_from(data, HEADER_SIZE)
    return Discover(nonce=nonce, board_id=board_id)


def _dec_announce(board_id: int, data: bytes | bytearray | memoryview) -> Announce:
    major, minor, patch, proto, rotor, hypo, rate, nonce = _ANNOUNCE.unpack_from(data, HEADER_SIZE)
    if rotor == 0 or hypo == 0:
        raise DecodeError(DecodeError.PAYLOAD, 'ANNOUNCE encoder resolution is 0 counts/rev')
    return Announce(board_id, (major, minor, patch), proto, rotor, hypo, rate, nonce)


def _dec_session_start(board_id: int, data: bytes | bytearray | memoryview) -> SessionStart:
    f = _SESSION_START.unpack_from(data, HEADER_SIZE)
    _finite('SESSION_START limits', *f[3:7])
    return SessionStart(board_id, *f)


def _dec_session_ack(board_id: int, data: bytes | bytearray | memoryview) -> SessionAck:
    session_id, status = _SESSION_ACK.unpack_from(data, HEADER_SIZE)
    return SessionAck(board_id, session_id, status)


def _dec_heartbeat(board_id: int, data: bytes | bytearray | memoryview) -> Heartbeat:
    return Heartbeat(board_id, *_HEARTBEAT.unpack_from(data, HEADER_SIZE))


def _dec_session_end(board_id: int, data: bytes | bytearray | memoryview) -> SessionEnd:
    (session_id,) = _SESSION_END.unpack_from(data, HEADER_SIZE)
    return SessionEnd(board_id, session_id)


_DECODERS: dict[PacketType, Callable[[int, bytes | bytearray | memoryview], Packet]] = {
    PacketType.DISCOVER: _dec_discover,
    PacketType.ANNOUNCE: _dec_announce,
    PacketType.SESSION_START: _dec_session_start,
    PacketType.SESSION_ACK: _dec_session_ack,
    PacketType.STATUS: _dec_status,
    PacketType.COMMAND: _dec_command,
    PacketType.HEARTBEAT: _dec_heartbeat,
    PacketType.SESSION_END: _dec_session_end,
}

_TYPE_OF: dict[type, PacketType] = {
    Discover: PacketType.DISCOVER,
    Announce: PacketType.ANNOUNCE,
    SessionStart: PacketType.SESSION_START,
    SessionAck: PacketType.SESSION_ACK,
    Status: PacketType.STATUS,
    Command: PacketType.COMMAND,
    Heartbeat: PacketType.HEARTBEAT,
    SessionEnd: PacketType.SESSION_END,
}


def sequence_delta(new: int, last: int) -> int:
    """Signed distance new - last of two u32 sequence numbers, across the 2^32 wrap.

    Result in [-2^31, 2^31): 1 = next in order, > 1 = a gap of (delta - 1) packets,
    0 = duplicate, < 0 = late (reordered) packet.
    """
    return ((new - last + (1 << 31)) & 0xFFFFFFFF) - (1 << 31)
