"""The compiled CDR serializers against rclpy's and rosbags' (two independent implementations).

Fast DDS leaves padding bytes uninitialized and sizes a payload by its worst-case alignment
(rosbags' reader refuses such a payload: its size does not match), so rclpy's bytes are not a
byte-for-byte reference: each filled message must (1) come back equal
through rclpy's deserialize_message and (2) equal, byte for byte, rosbags' serialization of the
message rosbags reads from rclpy's bytes (zeroed padding, exact length).
"""

from __future__ import annotations

import math
from pathlib import Path
import random
import struct
from typing import Any

from ament_index_python.packages import get_package_share_directory
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, Twist
import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosidl_parser import definition as idl
from sensor_msgs.msg import JointState

from jimi_common import cdr
import jimi_msgs.msg as jimi_msgs

JIMI_TYPES = [
    getattr(jimi_msgs, name)
    for name in sorted(dir(jimi_msgs))
    if hasattr(getattr(jimi_msgs, name), 'SLOT_TYPES')
]
TYPES = [*JIMI_TYPES, JointState, PoseStamped, Twist, DiagnosticArray]
_INT_RANGES = {
    'uint8': (0, 255), 'int8': (-128, 127), 'uint16': (0, 65535), 'int16': (-32768, 32767),
    'uint32': (0, 2**32 - 1), 'int32': (-(2**31), 2**31 - 1),
    'uint64': (0, 2**64 - 1), 'int64': (-(2**63), 2**63 - 1),
}  # fmt: skip
_NUMPY = {'double': np.float64, 'float': np.float32, **{k: getattr(np, k) for k in _INT_RANGES}}


def _basic(rng: random.Random, typename: str) -> Any:
    if typename == 'boolean':
        return rng.random() < 0.5
    if typename == 'octet':
        return bytes([rng.randrange(256)])
    if typename in _INT_RANGES:
        return rng.randint(*_INT_RANGES[typename])
    value = rng.uniform(-1e3, 1e3)
    return struct.unpack('<f', struct.pack('<f', value))[0] if typename == 'float' else value


def _value(rng: random.Random, kind: Any) -> Any:
    if isinstance(kind, idl.BasicType):
        return _basic(rng, kind.typename)
    if isinstance(kind, idl.AbstractString):
        return ''.join(rng.choice('abcxyz_/') for _ in range(rng.randrange(9)))
    if isinstance(kind, idl.NamespacedType):
        module = __import__('.'.join(kind.namespaces), fromlist=[kind.name])
        return _filled(rng, getattr(module, kind.name))
    if isinstance(kind, (idl.Array, idl.AbstractSequence)):
        n = kind.size if isinstance(kind, idl.Array) else rng.randrange(4)
        items = [_value(rng, kind.value_type) for _ in range(n)]
        value = kind.value_type
        if isinstance(value, idl.BasicType) and value.typename in _NUMPY:
            return np.array(items, dtype=_NUMPY[value.typename])
        return items
    raise AssertionError(f'no filler for {kind}')


def _filled(rng: random.Random, msg_type: Any) -> Any:
    msg = msg_type()
    for field, kind in zip(
        msg_type.get_fields_and_field_types(), msg_type.SLOT_TYPES, strict=True
    ):
        setattr(msg, field, _value(rng, kind))
    return msg


@pytest.fixture(scope='module')
def rosbags_store() -> Any:
    store = get_typestore(Stores.ROS2_JAZZY)
    msg_dir = Path(get_package_share_directory('jimi_msgs')) / 'msg'
    types = {}
    for path in sorted(msg_dir.glob('*.msg')):
        types.update(get_types_from_msg(path.read_text(), f'jimi_msgs/msg/{path.stem}'))
    store.register(types)
    return store


def _type_name(msg_type: Any) -> str:
    return f'{msg_type.__module__.split(".")[0]}/msg/{msg_type.__name__}'


@pytest.mark.parametrize('msg_type', TYPES, ids=lambda t: t.__name__)
def test_compiled_bytes_match_rclpy_and_rosbags(msg_type: Any, rosbags_store: Any) -> None:
    serialize = cdr.compile_serializer(msg_type)
    rng = random.Random(msg_type.__name__)
    for k in range(30):
        msg = msg_type() if k == 0 else _filled(rng, msg_type)
        ours = serialize(msg)
        assert deserialize_message(ours, msg_type) == msg
        # rosbags' reader, without its check that the payload ends where the message does
        reference = serialize_message(msg)
        msgdef = rosbags_store.get_msgdef(_type_name(msg_type))
        decoded, end = msgdef.deserialize_cdr_le(reference[4:], 0, msgdef.cls, rosbags_store)
        canonical = bytes(rosbags_store.serialize_cdr(decoded, _type_name(msg_type)))
        assert ours == canonical, f'{msg_type.__name__} sample {k}'
        assert len(ours) == 4 + end <= len(reference)  # exactly the message, no worst-case pad


def test_lists_and_arrays_of_other_widths_are_converted() -> None:
    """A sequence that holds a list (check_fields off) or another dtype is packed by value."""
    msg = JointState(position=[0.5, -1.25])
    msg._velocity = [1, 2]  # what a node writing the slot directly leaves there
    msg._effort = np.array([3.0], dtype=np.float32)
    back = deserialize_message(cdr.compile_serializer(JointState)(msg), JointState)
    assert list(back.velocity) == [1.0, 2.0] and list(back.effort) == [3.0]
    assert list(back.position) == [0.5, -1.25]


def test_out_of_range_values_raise_like_rclpy() -> None:
    msg = jimi_msgs.ActuatorState()
    msg._board_id = 70000  # uint16
    with pytest.raises(struct.error):
        cdr.compile_serializer(jimi_msgs.ActuatorState)(msg)


def test_unsupported_types_fall_back_to_rclpy() -> None:
    class Wide:  # a wide string field: not compiled
        SLOT_TYPES = (idl.UnboundedWString(),)

        @staticmethod
        def get_fields_and_field_types() -> dict[str, str]:
            return {'text': 'wstring'}

    with pytest.raises(cdr.UnsupportedTypeError, match='UnboundedWString'):
        cdr.compile_serializer(Wide)
    assert cdr.serializer(Wide) is serialize_message
    assert cdr.serializer(JointState) is cdr.serializer(JointState)  # compiled once


def test_nan_and_inf_round_trip() -> None:
    msg = jimi_msgs.ActuatorState(rotor_velocity=math.nan, spring_torque=math.inf)
    raw = cdr.serializer(jimi_msgs.ActuatorState)(msg)
    back = deserialize_message(raw, jimi_msgs.ActuatorState)
    assert math.isnan(back.rotor_velocity) and back.spring_torque == math.inf
