"""Vicon Tracker UDP stream codec: the documented layout, round trips, occlusion, fuzzing."""

import random
import struct

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
import pytest

from jimi_hardware.errors import DecodeError
from jimi_hardware.vicon_stream import (
    OBJECT_DATA_SIZE,
    ViconFrame,
    ViconItem,
    decode_frame,
    encode_frame,
)

finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
names = st.text(
    alphabet=st.characters(min_codepoint=33, max_codepoint=126), min_size=1, max_size=24
)
items = st.builds(
    ViconItem, names, st.tuples(finite, finite, finite), st.tuples(finite, finite, finite)
)
frames = st.builds(ViconFrame, st.integers(0, 0xFFFFFFFF), st.lists(items, max_size=6).map(tuple))


def test_layout_of_one_object_matches_the_tracker_stream():
    frame = ViconFrame(1234, (ViconItem('body', (100.0, -20.5, 900.0), (0.1, -0.2, 0.3)),))
    data = encode_frame(frame, pad_to=256)
    assert len(data) == 256 and not any(data[5 + 75 :])
    assert struct.unpack_from('<IB', data, 0) == (1234, 1)
    assert struct.unpack_from('<BH', data, 5) == (0, OBJECT_DATA_SIZE) == (0, 72)
    assert data[8:12] == b'body' and not any(data[12:32])
    assert struct.unpack_from('<6d', data, 32) == (100.0, -20.5, 900.0, 0.1, -0.2, 0.3)
    assert decode_frame(data) == frame


@settings(max_examples=400, deadline=None)
@given(frames, st.sampled_from([0, 256, 512, 1024]))
def test_frames_round_trip(frame, pad):
    assert decode_frame(encode_frame(frame, pad_to=pad)) == frame


def test_all_zero_pose_is_occlusion_and_nothing_else_is():
    assert ViconItem('thigh', (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)).occluded
    assert not ViconItem('thigh', (0.0, 0.0, 0.0), (0.0, 1e-9, 0.0)).occluded
    assert not ViconItem('thigh', (1.0, 0.0, 0.0), (0.0, 0.0, 0.0)).occluded


def test_unknown_item_ids_are_skipped_by_their_size():
    body = encode_frame(ViconFrame(9, (ViconItem('shank', (1.0, 2.0, 3.0), (0, 0, 0)),)))
    # frame with 2 items: an unknown item id 7 carrying 5 bytes, then the object
    data = struct.pack('<IB', 9, 2) + struct.pack('<BH', 7, 5) + b'abcde' + body[5:]
    frame = decode_frame(data)
    assert [i.name for i in frame.items] == ['shank']


@pytest.mark.parametrize(
    ('data', 'reason'),
    [
        (b'\x01\x02', DecodeError.SHORT),
        (struct.pack('<IB', 1, 1) + b'\x00', DecodeError.LENGTH),
        (struct.pack('<IB', 1, 1) + struct.pack('<BH', 0, 72) + bytes(10), DecodeError.LENGTH),
        (struct.pack('<IB', 1, 1) + struct.pack('<BH', 0, 8) + bytes(8), DecodeError.PAYLOAD),
        (
            struct.pack('<IB', 1, 1)
            + struct.pack('<BH', 0, 72)
            + b'\xff' * 24
            + struct.pack('<6d', 0, 0, 0, 0, 0, 0),
            DecodeError.PAYLOAD,
        ),
        (
            struct.pack('<IB', 1, 1)
            + struct.pack('<BH', 0, 72)
            + b'a' * 24
            + struct.pack('<6d', float('nan'), 0, 0, 0, 0, 0),
            DecodeError.PAYLOAD,
        ),
    ],
)
def test_malformed_frames_raise_decode_error(data, reason):
    with pytest.raises(DecodeError) as info:
        decode_frame(data)
    assert info.value.reason == reason


def test_encoder_refuses_names_it_cannot_send():
    with pytest.raises(ValueError, match='longer than 24'):
        encode_frame(ViconFrame(0, (ViconItem('x' * 25, (0, 0, 0), (0, 0, 0)),)))


def _parse_or_decode_error(data: bytes) -> None:
    try:
        frame = decode_frame(data)
    except DecodeError as err:
        assert err.reason in DecodeError.REASONS
    else:
        assert len(frame.items) <= data[4]


def _seed_frames() -> list[bytes]:
    rng = random.Random(11)
    out = []
    for k in range(64):
        items = tuple(
            ViconItem(
                f'obj{j}',
                tuple(rng.uniform(-5e3, 5e3) for _ in range(3)),
                tuple(rng.uniform(-3.2, 3.2) for _ in range(3)),
            )
            for j in range(k % 4)
        )
        out.append(encode_frame(ViconFrame(rng.getrandbits(32), items), pad_to=(k % 3) * 128))
    return out


SEEDS = _seed_frames()
FUZZ = settings(max_examples=25_000, deadline=None, suppress_health_check=list(HealthCheck))


@pytest.mark.slow
@FUZZ
@given(st.binary(max_size=200))
def test_fuzz_random_bytes_only_decode_error(data):
    _parse_or_decode_error(data)


@pytest.mark.slow
@FUZZ
@given(st.integers(0, len(SEEDS) - 1), st.binary(max_size=10), st.integers(0, 400))
def test_fuzz_mutated_frames_only_decode_error(seed, flips, cut):
    # flips: byte pairs (position, new value); cut: truncate the datagram there
    data = bytearray(SEEDS[seed])
    for index, value in zip(flips[::2], flips[1::2], strict=False):
        if data:
            data[index % len(data)] = value
    _parse_or_decode_error(bytes(data[:cut]))
