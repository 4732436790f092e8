"""Board protocol codec: round trips, the documented layout, the error contract, fuzzing."""

import math
import random
import struct
import zlib

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
import pytest

from jimi_hardware import protocol as proto
from jimi_hardware.errors import DecodeError

u16 = st.integers(0, 0xFFFE)
u32 = st.integers(0, 0xFFFFFFFF)
u64 = st.integers(0, (1 << 64) - 1)
i32 = st.integers(-(1 << 31), (1 << 31) - 1)
u8 = st.integers(0, 255)
f32 = st.floats(width=32, allow_nan=False, allow_infinity=False)
mode = st.sampled_from(list(proto.Mode))

packets = st.one_of(
    st.builds(proto.Discover, nonce=u32, board_id=st.integers(0, 0xFFFF)),
    st.builds(
        proto.Announce,
        u16,
        st.tuples(u8, u8, u8),
        u8,
        st.integers(1, 0xFFFFFFFF),
        st.integers(1, 0xFFFFFFFF),
        st.integers(0, 0xFFFF),
        u32,
    ),
    st.builds(
        proto.SessionStart,
        u16,
        u32,
        st.integers(0, 0xFFFF),
        st.integers(0, 0xFFFF),
        f32,
        f32,
        f32,
        f32,
        st.integers(0, 0xFFFF),
    ),
    st.builds(proto.SessionAck, u16, u32, u8),
    st.builds(proto.Status, u16, u32, u32, u64, i32, i32, f32, f32, f32, f32, mode, u8, u32, u32),
    st.builds(proto.Command, u16, u32, u32, mode, f32, f32, f32, f32, u32),
    st.builds(proto.Heartbeat, u16, u32, u32, u64),
    st.builds(proto.SessionEnd, u16, u32),
)


@settings(max_examples=1000, deadline=None)
@given(packets)
def test_every_packet_round_trips_bit_exact(packet):
    data = proto.encode(packet)
    assert len(data) == proto.HEADER_SIZE + proto.PAYLOAD_SIZES[proto.packet_type(packet)] + 4
    assert proto.decode(data) == packet  # f32 values are exact f32s, so equality is exact
    assert proto.encode(proto.decode(data)) == data


def test_status_layout_matches_docs_protocol_md():
    status = proto.Status(
        board_id=0x0102,
        session_id=0xA1B2C3D4,
        sequence=7,
        board_time_us=123_456_789,
        rotor_count=-8192,
        hypo_count=4096,
        motor_current=1.5,
        bus_voltage=42.0,
        applied_duty=-0.25,
        rotor_velocity=math.nan,
        mode=proto.Mode.VOLTAGE,
        flags=proto.STATUS_FLAG_ARMED,
        fault_flags=proto.Fault.OVERVOLTAGE | proto.Fault.LIMIT,
        last_command_sequence=6,
    )
    data = proto.encode(status)
    assert len(data) == 62
    assert data[:2] == b'JM'  # magic 0x4D4A little-endian
    assert data[2] == proto.PROTOCOL_VERSION and data[3] == proto.PacketType.STATUS
    assert struct.unpack_from('<HH', data, 4) == (0x0102, 50)
    assert struct.unpack_from('<IIQii', data, 8) == (0xA1B2C3D4, 7, 123_456_789, -8192, 4096)
    assert struct.unpack_from('<fff', data, 32) == (1.5, 42.0, -0.25)
    assert math.isnan(struct.unpack_from('<f', data, 44)[0])
    assert data[48] == 2 and data[49] == 1
    assert struct.unpack_from('<II', data, 50) == (2 | 1024, 6)
    assert struct.unpack_from('<I', data, 58)[0] == zlib.crc32(data[:58])
    decoded = proto.decode(data)
    assert isinstance(decoded, proto.Status) and decoded.armed
    assert math.isnan(decoded.rotor_velocity)


def _valid_status() -> bytes:
    return proto.encode(proto.Status(1, 2, 3, 4, 5, 6, 0.5, 40.0, 0.1, 0.0, 1, 1, 0, 0))


def _recrc(body: bytes) -> bytes:
    return body + zlib.crc32(body).to_bytes(4, 'little')


@pytest.mark.parametrize(
    ('mutate', 'reason'),
    [
        (lambda d: d[:11], DecodeError.SHORT),
        (lambda d: b'XX' + d[2:], DecodeError.MAGIC),
        (lambda d: _recrc(d[:2] + bytes([2]) + d[3:-4]), DecodeError.VERSION),
        (lambda d: d[:-5] + d[-4:], DecodeError.LENGTH),
        (lambda d: d[:20] + bytes([d[20] ^ 1]) + d[21:], DecodeError.CRC),
        (lambda d: _recrc(d[:3] + bytes([99]) + d[4:-4]), DecodeError.TYPE),
        # a STATUS header whose payload has the size of a COMMAND: right CRC, wrong size
        (lambda d: _recrc(d[:6] + struct.pack('<H', 29) + d[8:37]), DecodeError.PAYLOAD),
        # infinite bus voltage (offset 8 + 28): a sensor value must be finite
        (lambda d: _recrc(d[:36] + struct.pack('<f', math.inf) + d[40:-4]), DecodeError.PAYLOAD),
        # unknown mode 9 at offset 8 + 40
        (lambda d: _recrc(d[:48] + bytes([9]) + d[49:-4]), DecodeError.PAYLOAD),
    ],
)
def test_each_malformation_raises_decode_error_with_its_reason(mutate, reason):
    with pytest.raises(DecodeError) as info:
        proto.decode(mutate(_valid_status()))
    assert info.value.reason == reason
    assert str(info.value).startswith(reason)


def test_decode_error_refuses_an_undocumented_reason():
    with pytest.raises(ValueError, match='not in'):
        DecodeError('mystery', 'x')


def test_sequence_delta_across_the_wrap():
    assert proto.sequence_delta(5, 4) == 1
    assert proto.sequence_delta(0, 0xFFFFFFFF) == 1
    assert proto.sequence_delta(2, 0xFFFFFFFE) == 4
    assert proto.sequence_delta(4, 4) == 0
    assert proto.sequence_delta(0xFFFFFFFF, 1) == -2


# -- fuzzing: >= 100k inputs in total over this module and test_driver_vicon_stream.py ------


def _decode_or_decode_error(data: bytes) -> None:
    try:
        packet = proto.decode(data)
    except DecodeError as err:
        assert err.reason in DecodeError.REASONS
    else:  # anything accepted re-encodes and decodes again (NaN bit patterns may differ)
        assert type(proto.decode(proto.encode(packet))) is type(packet)


def _seed_packets() -> list[bytes]:
    """Valid datagrams of every type with varied field values (cheap fuzz seeds)."""
    rng = random.Random(7)
    out = []
    for _ in range(64):
        f = [rng.uniform(-1e3, 1e3) for _ in range(4)]
        u = [rng.getrandbits(32) for _ in range(4)]
        out += [
            proto.encode(proto.Discover(u[0])),
            proto.encode(proto.Announce(u[1] & 0xFFFF, (1, 2, 3), 1, 8192, 4096, 1000, u[2])),
            proto.encode(proto.SessionStart(7, u[0], 1000, 50, f[0], 0.5, f[1], f[2], 500)),
            proto.encode(proto.SessionAck(7, u[1], u[2] & 0xFF)),
            proto.encode(
                proto.Status(7, u[0], u[1], u[2], -5, 9, f[0], f[1], f[2], f[3], 1, 1, u[3], 3)
            ),
            proto.encode(proto.Command(7, u[0], u[1], 2, f[0], f[1], f[2], f[3], u[3])),
            proto.encode(proto.Heartbeat(7, u[0], u[1], u[2])),
            proto.encode(proto.SessionEnd(7, u[0])),
        ]
    return out


SEEDS = _seed_packets()
FUZZ = settings(max_examples=25_000, deadline=None, suppress_health_check=list(HealthCheck))


@pytest.mark.slow
@FUZZ
@given(st.binary(max_size=80))
def test_fuzz_random_bytes_only_decode_error(data):
    _decode_or_decode_error(data)


@pytest.mark.slow
@FUZZ
@given(st.integers(0, len(SEEDS) - 1), st.binary(max_size=8), st.booleans())
def test_fuzz_mutated_valid_packets_only_decode_error(seed, flips, fix_crc):
    # flips: byte pairs (position, new value); fix_crc reaches the payload checks
    data = bytearray(SEEDS[seed])
    for index, value in zip(flips[::2], flips[1::2], strict=False):
        data[index % len(data)] = value
    if fix_crc:
        data[-4:] = zlib.crc32(data[:-4]).to_bytes(4, 'little')
    _decode_or_decode_error(bytes(data))
