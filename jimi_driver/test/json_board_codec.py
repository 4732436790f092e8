"""A board codec deliberately unlike jimi_v1, to show the driver does not depend on its format.

Text instead of binary: ``JSONB`` + one JSON object {"type": ..., "fields": {...}} + a line
break + the first 8 hex digits of the SHA-256 of what precedes. Variable length, doubles kept
as doubles (jimi_v1 sends f32), field names on the wire. Registered in the tests through an
entry point of ``jimi_hardware.board_codecs``, as a lab's own package would register its codec.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from typing import Any

from jimi_driver.errors import DecodeError
from jimi_hardware import protocol as proto

PREFIX = b'JSONB'
TYPES = {
    cls.__name__: cls
    for cls in (
        proto.Discover,
        proto.Announce,
        proto.SessionStart,
        proto.SessionAck,
        proto.Status,
        proto.Command,
        proto.Heartbeat,
        proto.SessionEnd,
    )
}


def _digest(body: bytes) -> bytes:
    return hashlib.sha256(body).hexdigest()[:8].encode()


class JsonBoardCodec:
    """The codec object the entry point names."""

    name = 'json_test'
    max_packet_size = 4096

    def encode(self, packet: Any) -> bytes:
        if type(packet).__name__ not in TYPES:
            raise TypeError(f'not a protocol packet: {type(packet).__name__}')
        fields = dataclasses.asdict(packet)
        body = PREFIX + json.dumps({'type': type(packet).__name__, 'fields': fields}).encode()
        return body + b'\n' + _digest(body)

    def decode(self, data: bytes | bytearray | memoryview) -> Any:
        raw = bytes(data)
        if len(raw) < len(PREFIX) + 10:
            raise DecodeError(DecodeError.SHORT, f'{len(raw)} bytes')
        if not raw.startswith(PREFIX):
            raise DecodeError(DecodeError.MAGIC, repr(raw[: len(PREFIX)]))
        body, _, digest = raw.rpartition(b'\n')
        if digest != _digest(body):
            raise DecodeError(DecodeError.CRC, 'sha256 mismatch')
        try:
            message = json.loads(body[len(PREFIX) :])
            cls = TYPES.get(message['type'])
            if cls is None:
                raise DecodeError(DecodeError.TYPE, str(message['type']))
            fields = message['fields']
            if 'firmware' in fields:
                fields['firmware'] = tuple(fields['firmware'])
            return cls(**fields)
        except DecodeError:
            raise
        except (ValueError, KeyError, TypeError) as exc:
            raise DecodeError(DecodeError.PAYLOAD, str(exc)) from None


CODEC = JsonBoardCodec()
