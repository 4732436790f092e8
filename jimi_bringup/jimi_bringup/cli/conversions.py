"""Message <-> Python data <-> YAML, through rosidl introspection (``SLOT_TYPES``).

``ros2cli``'s ``rosidl_runtime_py`` is not installable from our registries, so this module is
the one place where ROS messages meet plain data: ``message_to_data`` (for ``topic echo``),
``data_to_message`` (for ``topic pub``, with errors naming the field path), type-name
resolution (``jimi_msgs/msg/ActuatorState`` or ``jimi_msgs/ActuatorState``) and field paths
(``--field header.stamp.sec``). No rclpy here: only the generated message classes.
"""

from __future__ import annotations

import array
from collections.abc import Callable, Mapping
import difflib
import importlib
import re
from typing import Any

from rosidl_parser import definition as rdef
import yaml

from jimi_bringup.cli.errors import MessageFieldError, UnknownTypeError

_TYPE_RE = re.compile(r'^(?P<pkg>[A-Za-z][\w]*)/(?:(?P<kind>msg|srv|action)/)?(?P<name>[A-Z]\w*)$')
_INTEGER_RANGES = {
    'int8': (-(2**7), 2**7 - 1),
    'uint8': (0, 2**8 - 1),
    'int16': (-(2**15), 2**15 - 1),
    'uint16': (0, 2**16 - 1),
    'int32': (-(2**31), 2**31 - 1),
    'uint32': (0, 2**32 - 1),
    'int64': (-(2**63), 2**63 - 1),
    'uint64': (0, 2**64 - 1),
    'char': (0, 255),
    'octet': (0, 255),
}
NowFn = Callable[[], int]  # current time [ns] (node clock)
_FLOATS = {'float', 'double', 'long double'}


def normalize_type_name(name: str, kind: str = 'msg') -> str:
    """``pkg/Name`` or ``pkg/msg/Name`` -> ``pkg/msg/Name``; UnknownTypeError if malformed."""
    match = _TYPE_RE.match(name.strip())
    if match is None:
        msg = f'{name!r} is not a type name: expected <package>/{kind}/<Type> or <package>/<Type>'
        raise UnknownTypeError(msg) from None
    return f'{match["pkg"]}/{match["kind"] or kind}/{match["name"]}'


def resolve_type(name: str, kind: str = 'msg') -> Any:
    """The generated Python class of a message (or service) type name."""
    pkg, sub, cls_name = normalize_type_name(name, kind).split('/')
    try:
        module = importlib.import_module(f'{pkg}.{sub}')
    except ImportError:
        msg = f'unknown type {name!r}: no Python package {pkg}.{sub} (is {pkg} built and sourced?)'
        raise UnknownTypeError(msg) from None
    cls = getattr(module, cls_name, None)
    if cls is None:
        known = sorted(n for n in dir(module) if n[:1].isupper() and not n.startswith('_'))
        hint = [n for n in known if n.lower() == cls_name.lower()]
        hint = hint or difflib.get_close_matches(cls_name, known, n=1)
        msg = f'unknown type {name!r}: {pkg}.{sub} has no {cls_name} (types: {", ".join(known)})'
        if hint:
            msg += f'; did you mean {pkg}/{sub}/{hint[0]}?'
        raise UnknownTypeError(msg) from None
    return cls


def type_name_of(msg_or_cls: Any) -> str:
    """``pkg/msg/Name`` of a message instance or class."""
    cls = msg_or_cls if isinstance(msg_or_cls, type) else type(msg_or_cls)
    pkg, sub = cls.__module__.split('.')[:2]
    return f'{pkg}/{sub}/{cls.__name__}'


def is_message(value: Any) -> bool:
    """True for an instance of a generated message class."""
    return hasattr(type(value), 'SLOT_TYPES') and hasattr(
        type(value), 'get_fields_and_field_types'
    )


def _fields(cls: Any) -> list[tuple[str, Any]]:
    return list(zip(cls.get_fields_and_field_types(), cls.SLOT_TYPES, strict=True))


def message_to_data(msg: Any) -> Any:
    """A message as nested dicts / lists / scalars (field order kept), ready for YAML."""
    if is_message(msg):
        data = {}
        for name, slot in _fields(type(msg)):
            value = getattr(msg, name)
            if isinstance(slot, rdef.BasicType) and slot.typename == 'octet':
                data[name] = value[0] if isinstance(value, bytes) else int(value)
            else:
                data[name] = message_to_data(value)
        return data
    if isinstance(msg, bytes):
        return list(msg)
    if isinstance(msg, (list, tuple, array.array)):
        return [message_to_data(v) for v in msg]
    if hasattr(msg, 'tolist'):  # numpy arrays of fixed-size numeric fields
        return msg.tolist()
    return msg


def _convert_basic(typename: str, value: Any, path: str) -> Any:
    if typename == 'boolean':
        if not isinstance(value, bool):
            raise MessageFieldError(f'field {path!r}: expected true/false, got {value!r}')
        return value
    if typename in _FLOATS:
        if isinstance(value, str):  # YAML 1.1 reads '1e-9' (no dot) as a string
            try:
                return float(value)
            except ValueError:
                pass
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise MessageFieldError(
                f'field {path!r}: expected a number ({typename}), got {value!r}'
            )
        return float(value)
    if typename in _INTEGER_RANGES:
        if typename in ('char', 'octet') and isinstance(value, str) and len(value) == 1:
            value = ord(value)
        if isinstance(value, bool) or not isinstance(value, int):
            raise MessageFieldError(
                f'field {path!r}: expected an integer ({typename}), got {value!r}'
            )
        lo, hi = _INTEGER_RANGES[typename]
        if not lo <= value <= hi:
            raise MessageFieldError(
                f'field {path!r}: {value} is out of the {typename} range [{lo}, {hi}]'
            )
        return bytes([value]) if typename == 'octet' else value
    raise MessageFieldError(
        f'field {path!r}: unsupported basic type {typename}'
    )  # pragma: no cover


def _convert(slot: Any, current: Any, value: Any, path: str, now: NowFn | None) -> Any:
    if isinstance(slot, rdef.NamespacedType):
        cls = type(current)
        name = '/'.join(slot.namespaced_name())
        if value == 'now' and name == 'builtin_interfaces/msg/Time':
            value = _stamp(now, path)
        elif value == 'auto' and name == 'std_msgs/msg/Header':
            value = {'stamp': _stamp(now, path)}
        return data_to_message(cls, value, path=path, base=current, now=now)
    if isinstance(slot, rdef.AbstractGenericString):
        if not isinstance(value, str):
            raise MessageFieldError(f'field {path!r}: expected a string, got {value!r}')
        if (
            isinstance(slot, (rdef.BoundedString, rdef.BoundedWString))
            and len(value) > slot.maximum_size
        ):
            raise MessageFieldError(
                f'field {path!r}: string longer than its bound {slot.maximum_size}'
            )
        return value
    if isinstance(slot, rdef.BasicType):
        return _convert_basic(slot.typename, value, path)
    if isinstance(slot, rdef.AbstractNestedType):
        if not isinstance(value, list):
            raise MessageFieldError(f'field {path!r}: expected a list, got {value!r}')
        if isinstance(slot, rdef.Array) and len(value) != slot.size:
            raise MessageFieldError(
                f'field {path!r}: expected exactly {slot.size} elements, got {len(value)}'
            )
        if isinstance(slot, rdef.BoundedSequence) and len(value) > slot.maximum_size:
            raise MessageFieldError(
                f'field {path!r}: {len(value)} elements exceed the bound {slot.maximum_size}'
            )
        inner = slot.value_type
        if isinstance(inner, rdef.NamespacedType):
            element_cls = resolve_type('/'.join(inner.namespaced_name()))
            return [
                data_to_message(element_cls, v, path=f'{path}[{i}]', now=now)
                for i, v in enumerate(value)
            ]
        converted = [_convert(inner, None, v, f'{path}[{i}]', now) for i, v in enumerate(value)]
        if isinstance(inner, rdef.BasicType) and inner.typename == 'octet':
            return b''.join(converted)
        return converted
    raise MessageFieldError(f'field {path!r}: unsupported field type {slot!r}')  # pragma: no cover


def _stamp(now: NowFn | None, path: str) -> dict[str, int]:
    if now is None:
        raise MessageFieldError(f'field {path!r}: "now"/"auto" need a clock here')
    ns = now()
    return {'sec': ns // 1_000_000_000, 'nanosec': ns % 1_000_000_000}


def data_to_message(
    cls: Any, data: Any, *, path: str = '', base: Any = None, now: NowFn | None = None
) -> Any:
    """Build a ``cls`` message from a mapping (missing fields keep their defaults).

    Like ``ros2 topic pub``, a ``builtin_interfaces/Time`` field given as ``now`` and a
    ``std_msgs/Header`` given as ``auto`` are stamped with ``now()`` [ns] (the node clock).

    Raises MessageFieldError naming the field path for an unknown field, a value of the wrong
    type, an integer out of range or an array of the wrong length.
    """
    msg = cls() if base is None else base
    if data is None:
        return msg
    if not isinstance(data, Mapping):
        where = f'field {path!r}' if path else 'the message'
        raise MessageFieldError(
            f'{where} ({type_name_of(cls)}) needs a mapping of fields, got {data!r}'
        )
    fields = dict(_fields(cls))
    for key, value in data.items():
        sub_path = f'{path}.{key}' if path else str(key)
        if key not in fields:
            hint = difflib.get_close_matches(str(key), list(fields), n=1)
            raise MessageFieldError(
                f'unknown field {sub_path!r} of {type_name_of(cls)}'
                + (f' (did you mean {hint[0]!r}?)' if hint else '')
                + f'; its fields: {", ".join(fields)}'
            )
        setattr(msg, key, _convert(fields[key], getattr(msg, key), value, sub_path, now))
    return msg


def parse_yaml(text: str) -> Any:
    """YAML text -> data ('' = {}); MessageFieldError for malformed YAML."""
    try:
        return yaml.safe_load(text) if text.strip() else {}
    except yaml.YAMLError as exc:
        detail = ' '.join(str(exc).split())
        raise MessageFieldError(f'malformed YAML {text!r}: {detail}') from None


def yaml_to_message(cls: Any, text: str, now: NowFn | None = None) -> Any:
    """Parse ``text`` (YAML mapping, '' or '{}' = defaults) into a ``cls`` message."""
    return data_to_message(cls, parse_yaml(text), now=now)


def get_field(msg: Any, field_path: str) -> Any:
    """``msg.a.b`` for ``field_path`` ``'a.b'`` (list indices allowed: ``'position.0'``)."""
    value = msg
    walked = ''
    for part in field_path.split('.'):
        walked = f'{walked}.{part}' if walked else part
        if is_message(value) and part in value.get_fields_and_field_types():
            value = getattr(value, part)
        elif (
            part.lstrip('-').isdigit() and not is_message(value) and hasattr(value, '__getitem__')
        ):
            try:
                value = value[int(part)]
            except IndexError:
                raise MessageFieldError(f'field {walked!r}: index out of range') from None
        else:
            raise MessageFieldError(f'no field {walked!r} in {type_name_of(msg)}')
    return value


class _EchoDumper(yaml.SafeDumper):
    """YAML like ``ros2 topic echo``: block style, field order kept.

    SafeDumper writes floats so that YAML 1.1 reads them back as floats (``1.0e-09``, ``.nan``).
    """


def to_yaml(value: Any) -> str:
    """A message or field value as YAML text (no trailing separator)."""
    data = message_to_data(value)
    if not isinstance(data, (dict, list)):
        return str(data)
    text: str = yaml.dump(
        data, Dumper=_EchoDumper, default_flow_style=False, sort_keys=False, allow_unicode=True
    )
    return text.rstrip('\n')
