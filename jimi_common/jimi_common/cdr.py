"""CDR serialization of generated rclpy messages, compiled per type to a few struct packs.

rclpy's ``serialize_message`` converts a message field by field through the C type support:
~17-52 us per message on the robot's computer (an ActuatorState, 124 bytes, is the 52). The
container serializes every message it publishes for its recorder tap, ~10 per 1 ms period, so
that alone took a fifth of its I/O loop. ``serializer(msg_type)`` returns a function that writes
the same bytes (XCDR1 little endian, what rmw_fastrtps publishes) from the message's slots,
with each run of consecutive primitive fields packed by one precompiled ``struct.Struct``: a
few microseconds. Types it cannot compile (wide strings, bounded strings, octet or char
fields) fall back to ``serialize_message``. ``test_cdr.py`` holds both byte-equal on filled and
default messages of every type the suite publishes.

CDR aligns each primitive to its size relative to the start of the payload (after the 4-byte
encapsulation header); strings and sequences make the offset of what follows known only at
run time, so each packed run has one precompiled Struct per offset modulo 8.
"""

from __future__ import annotations

import array
from collections.abc import Callable
import struct
import sys
from typing import Any

import numpy as np
from rclpy.serialization import serialize_message
from rosidl_parser import definition as idl

ENCAPSULATION = b'\x00\x01\x00\x00'  # CDR little endian, no options
_HEADER = len(ENCAPSULATION)

# rosidl basic type -> (struct code, size [bytes]); CDR aligns each to its size
_PRIMITIVES: dict[str, tuple[str, int]] = {
    'boolean': ('?', 1),
    'octet': ('c', 1),  # a bytes object of length 1 in rclpy
    'uint8': ('B', 1),
    'int8': ('b', 1),
    'uint16': ('H', 2),
    'int16': ('h', 2),
    'uint32': ('I', 4),
    'int32': ('i', 4),
    'uint64': ('Q', 8),
    'int64': ('q', 8),
    'float': ('f', 4),
    'double': ('d', 8),
}
_DTYPES = {code: np.dtype('<' + code) for code, _ in _PRIMITIVES.values()}
_U32 = tuple(struct.Struct('<' + 'x' * ((-k) % 4) + 'I') for k in range(8))  # by offset % 8


class UnsupportedTypeError(Exception):
    """A field kind this module does not compile (the type falls back to rclpy)."""


def _pad(offset_mod8: int, align: int) -> int:
    return (-offset_mod8) % align


class _Run:
    """Consecutive primitive fields: one Struct per start offset modulo 8."""

    def __init__(self) -> None:
        self.fields: list[tuple[str, str, int]] = []  # (accessor, code, size)

    def structs(self) -> tuple[struct.Struct, ...]:
        out = []
        for start in range(8):
            fmt, pos = '<', start
            for _, code, size in self.fields:
                pad = _pad(pos % 8, size)
                fmt += 'x' * pad + code
                pos += pad + size
            out.append(struct.Struct(fmt))
        return tuple(out)


class _Compiler:
    """Emits the body of a writer function `w(b, m)` that appends m's CDR to bytearray b."""

    def __init__(self, consts: dict[str, Any] | None = None, counter: int = 0) -> None:
        self.consts: dict[str, Any] = {'_U32': _U32, '_numeric': _numeric_bytes}
        if consts is not None:  # a loop body: its names live in the enclosing function
            self.consts = consts
        self.lines: list[str] = []
        self.run: _Run | None = None
        self.counter = counter  # numbers the generated names, unique within one function

    def name(self, prefix: str, value: Any) -> str:
        self.counter += 1
        key = f'{prefix}{self.counter}'
        self.consts[key] = value
        return key

    def local(self, prefix: str) -> str:
        self.counter += 1
        return f'{prefix}{self.counter}'

    def flush(self) -> None:
        if self.run is not None and self.run.fields:
            s = self.name('_S', self.run.structs())
            args = ', '.join(acc for acc, _, _ in self.run.fields)
            self.lines.append(f'b += {s}[(len(b) - {_HEADER}) & 7].pack({args})')
        self.run = None

    def emit(self, line: str) -> None:
        self.flush()
        self.lines.append(line)

    def primitive(self, accessor: str, typename: str) -> None:
        code, size = _PRIMITIVES[typename]
        if self.run is None:
            self.run = _Run()
        self.run.fields.append((accessor, code, size))

    def string(self, accessor: str) -> None:
        s = self.local('s')
        self.emit(f'{s} = {accessor}.encode()')
        self.emit(f'b += _U32[(len(b) - {_HEADER}) & 7].pack(len({s}) + 1)')
        self.emit(f'b += {s}; b.append(0)')

    def count(self, accessor: str) -> None:
        self.emit(f'b += _U32[(len(b) - {_HEADER}) & 7].pack(len({accessor}))')

    def numeric_block(self, accessor: str, typename: str) -> None:
        """The elements of a numeric array or sequence (aligned once, then raw)."""
        code, size = _PRIMITIVES[typename]
        if typename in ('boolean', 'octet'):
            raise UnsupportedTypeError(f'{typename} arrays')
        # Fast CDR aligns the elements only when there are some
        self.emit(
            f'if len({accessor}): b += bytes((-(len(b) - {_HEADER})) % {size}); '
            f"b += _numeric({accessor}, '{code}')"
        )

    def member(self, accessor: str, kind: Any) -> None:
        if isinstance(kind, idl.BasicType):
            if kind.typename not in _PRIMITIVES:
                raise UnsupportedTypeError(f'basic type {kind.typename}')
            self.primitive(accessor, kind.typename)
        elif isinstance(kind, idl.UnboundedString):
            self.string(accessor)
        elif isinstance(kind, idl.NamespacedType):
            self.nested(accessor, kind)
        elif isinstance(kind, (idl.Array, idl.UnboundedSequence)):
            value = kind.value_type
            v = self.local('v')
            self.emit(f'{v} = {accessor}')
            if isinstance(kind, idl.UnboundedSequence):
                self.count(v)
            if isinstance(value, idl.BasicType):
                if value.typename not in _PRIMITIVES:
                    raise UnsupportedTypeError(f'array of {value.typename}')
                self.numeric_block(v, value.typename)
            else:
                e = self.local('e')
                body = _Compiler(self.consts, self.counter)
                body.member(e, value)
                body.flush()
                self.counter = body.counter
                self.emit(f'for {e} in {v}:')
                self.lines.extend('    ' + line for line in body.lines)
        else:
            raise UnsupportedTypeError(type(kind).__name__)

    def nested(self, accessor: str, kind: Any) -> None:
        msg_type = _import(kind)
        o = self.local('o')
        self.emit(f'{o} = {accessor}')
        for field, sub in _fields(msg_type):
            self.member(f'{o}._{field}', sub)


def _import(kind: Any) -> Any:
    module = __import__('.'.join(kind.namespaces), fromlist=[kind.name])
    return getattr(module, kind.name)


def _fields(msg_type: Any) -> list[tuple[str, Any]]:
    return list(zip(msg_type.get_fields_and_field_types(), msg_type.SLOT_TYPES, strict=True))


def _numeric_bytes(values: Any, code: str) -> bytes:
    """Little-endian bytes of a numpy array, array.array or list of numbers (struct code)."""
    if type(values) is array.array and values.typecode == code:  # what rclpy's setters store
        return values.tobytes()
    if type(values) is np.ndarray and values.dtype == _DTYPES[code]:
        return values.tobytes()
    return struct.pack(f'<{len(values)}{code}', *values)


def compile_serializer(msg_type: Any) -> Callable[[Any], bytes]:
    """The compiled serializer of msg_type (UnsupportedTypeError: a field kind it lacks)."""
    if sys.byteorder != 'little':
        raise UnsupportedTypeError('big-endian host')
    c = _Compiler()
    for field, kind in _fields(msg_type):
        c.member(f'm._{field}', kind)
    c.flush()
    body = '\n    '.join(c.lines) or 'pass'
    source = (
        f'def serialize(m):\n    b = bytearray(ENCAPSULATION)\n    {body}\n    return bytes(b)'
    )
    scope: dict[str, Any] = {'ENCAPSULATION': ENCAPSULATION, **c.consts}
    exec(compile(source, f'<cdr {msg_type.__name__}>', 'exec'), scope)
    fn: Callable[[Any], bytes] = scope['serialize']
    return fn


_CACHE: dict[Any, Callable[[Any], bytes]] = {}


def serializer(msg_type: Any) -> Callable[[Any], bytes]:
    """The fastest serializer of msg_type: compiled, or rclpy's where it cannot compile."""
    fn = _CACHE.get(msg_type)
    if fn is None:
        try:
            fn = compile_serializer(msg_type)
        except UnsupportedTypeError:
            fn = serialize_message
        _CACHE[msg_type] = fn
    return fn
