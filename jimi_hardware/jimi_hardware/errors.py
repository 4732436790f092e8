"""Errors of the hardware contract (wire codecs, board configuration, board safety).

Every error names what was wrong and, for values, the allowed range. The wire codecs raise only
`DecodeError` on bad input; a receiver counts those and keeps running.
"""

from __future__ import annotations


class HardwareError(Exception):
    """Base class of every error of jimi_hardware (and, through DriverError, of jimi_driver)."""


class DecodeError(HardwareError):
    """A datagram could not be decoded; `reason` says why (one of `DecodeError.REASONS`).

    This is the only exception the codecs (`protocol.decode`, `vicon_stream.decode_frame`) raise
    for bad input of any kind: a receiver counts it by `reason` and drops the datagram.
    """

    SHORT = 'short'  # fewer bytes than the fixed header (+ CRC)
    MAGIC = 'magic'  # the first bytes are not the protocol's magic number
    VERSION = 'version'  # protocol version this codec does not speak
    CRC = 'crc'  # CRC-32 mismatch: corrupted on the wire
    LENGTH = 'length'  # declared payload length disagrees with the datagram size
    TYPE = 'type'  # unknown packet type
    PAYLOAD = 'payload'  # payload size or content invalid for its type
    REASONS = (SHORT, MAGIC, VERSION, CRC, LENGTH, TYPE, PAYLOAD)

    def __init__(self, reason: str, detail: str) -> None:
        if reason not in self.REASONS:
            raise ValueError(f'DecodeError reason {reason!r} not in {self.REASONS}')
        super().__init__(f'{reason}: {detail}')
        self.reason = reason
        self.detail = detail


class ConfigError(HardwareError, ValueError):
    """A parameter or a YAML entry (boards, calibration, Vicon bodies) is missing or invalid."""
