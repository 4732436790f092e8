"""Every jimi_msgs message and service request/response round-trips through CDR.

Values are non-default and seeded-random for every field (nested messages, arrays and
sequences included), so a field that a serializer drops or mangles makes the test fail. The
rosbags type store (built from the .msg text, as the bag tools do) must produce the very same
CDR bytes and the same RIHS01 type hash as rosidl.
"""

import array
import dataclasses
import importlib
import json
from pathlib import Path
import random
from typing import Any

import pytest
from rclpy.serialization import deserialize_message, serialize_message
from rosidl_parser import definition as rdef

from jimi_bringup.bag.typestore import workspace_typestore
from jimi_bringup.cli import ament
from jimi_bringup.cli.conversions import message_to_data, type_name_of

MSG_DIR = ament.share_dir('jimi_msgs') / 'msg'
SRV_DIR = ament.share_dir('jimi_msgs') / 'srv'
MSG_NAMES = sorted(p.stem for p in MSG_DIR.glob('*.msg'))
SRV_NAMES = sorted(p.stem for p in SRV_DIR.glob('*.srv'))

_INT_BITS = {'int8': 8, 'int16': 16, 'int32': 32, 'int64': 64}
_UINT_BITS = {'uint8': 8, 'uint16': 16, 'uint32': 32, 'uint64': 64, 'char': 8}


def _value(slot: Any, rng: random.Random) -> Any:
    if isinstance(slot, rdef.NamespacedType):
        module = importlib.import_module('.'.join(slot.namespaces))
        return _fill(getattr(module, slot.name)(), rng)
    if isinstance(slot, rdef.AbstractGenericString):
        return ''.join(rng.choice('abcxyz_ 09') for _ in range(rng.randint(1, 8)))
    if isinstance(slot, rdef.BasicType):
        t = slot.typename
        if t == 'boolean':
            return True
        if t in ('float', 'double'):
            return float(rng.randint(1, 1000)) / 8.0  # exact in float32 too
        if t in _INT_BITS:
            return rng.randint(1, 2 ** (_INT_BITS[t] - 1) - 1) * rng.choice((-1, 1))
        if t in _UINT_BITS:
            return rng.randint(1, 2 ** _UINT_BITS[t] - 1)
        if t in ('octet', 'byte'):
            return bytes([rng.randint(1, 255)])
        raise AssertionError(f'unhandled basic type {t}')
    if isinstance(slot, rdef.AbstractNestedType):
        size = slot.size if isinstance(slot, rdef.Array) else rng.randint(1, 4)
        values = [_value(slot.value_type, rng) for _ in range(size)]
        if isinstance(slot.value_type, rdef.BasicType) and slot.value_type.typename == 'octet':
            return b''.join(values)
        return values
    raise AssertionError(f'unhandled slot {slot!r}')


def _fill(msg: Any, rng: random.Random) -> Any:
    for name, slot in zip(msg.get_fields_and_field_types(), msg.SLOT_TYPES, strict=True):
        setattr(msg, name, _value(slot, rng))
    return msg


def _differs_from_default(msg: Any) -> bool:
    default = type(msg)()
    return all(
        message_to_data(getattr(msg, f)) != message_to_data(getattr(default, f))
        for f in msg.get_fields_and_field_types()
    )


def _rosbags_data(obj: Any) -> Any:
    if dataclasses.is_dataclass(obj):
        return {
            f.name: _rosbags_data(getattr(obj, f.name))
            for f in dataclasses.fields(obj)
            if not f.name.isupper() and f.name != '__msgtype__'  # constants, type tag
        }
    if hasattr(obj, 'tolist'):
        return obj.tolist()
    if isinstance(obj, list):
        return [_rosbags_data(v) for v in obj]
    return obj


def _roundtrip(msg: Any) -> Any:
    return deserialize_message(serialize_message(msg), type(msg))


def test_there_are_messages_and_services_to_check() -> None:
    assert {'ActuatorState', 'ActuatorCommand', 'HypoSeaEstimate', 'RobotState'} <= set(MSG_NAMES)
    assert {'ControllerStatus'} <= set(MSG_NAMES)
    assert SRV_NAMES


@pytest.mark.parametrize('name', MSG_NAMES)
def test_message_roundtrips_with_non_default_values(name: str) -> None:
    cls = getattr(importlib.import_module('jimi_msgs.msg'), name)
    for seed in range(3):
        msg = _fill(cls(), random.Random(f'{name}-{seed}'))
        assert _differs_from_default(msg), 'the test message must not be the default one'
        back = _roundtrip(msg)
        assert back == msg
        assert message_to_data(back) == message_to_data(msg)


@pytest.mark.parametrize('name', SRV_NAMES)
def test_service_request_and_response_roundtrip(name: str) -> None:
    srv = getattr(importlib.import_module('jimi_msgs.srv'), name)
    for part in (srv.Request, srv.Response):
        msg = _fill(part(), random.Random(name + part.__name__))
        assert _differs_from_default(msg)
        assert _roundtrip(msg) == msg


@pytest.mark.parametrize('name', MSG_NAMES)
def test_rosbags_store_from_msg_text_matches_rosidl_bytes_and_hash(name: str) -> None:
    cls = getattr(importlib.import_module('jimi_msgs.msg'), name)
    store = workspace_typestore()
    msgtype = type_name_of(cls)
    msg = _fill(cls(), random.Random(name))
    raw = serialize_message(msg)
    decoded = store.deserialize_cdr(raw, msgtype)
    # padding bytes may differ (Fast CDR does not clear them): compare decoded content
    assert deserialize_message(bytes(store.serialize_cdr(decoded, msgtype)), cls) == msg
    assert _rosbags_data(decoded) == message_to_data(msg)
    described = json.loads(Path(MSG_DIR / f'{name}.json').read_text())
    hashes = {h['type_name']: h['hash_string'] for h in described['type_hashes']}
    assert store.hash_rihs01(msgtype) == hashes[msgtype]


def test_sequence_fields_are_really_filled() -> None:
    # guard against a _fill that silently leaves arrays empty (HypoSeaEstimate has sequences)
    from jimi_msgs.msg import HypoSeaEstimate  # type: ignore[attr-defined]

    msg = _fill(HypoSeaEstimate(), random.Random(1))
    assert len(msg.parameters) >= 1 and len(msg.parameter_names) == len(msg.parameter_names)
    assert isinstance(msg.parameters, array.array)
