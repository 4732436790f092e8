"""Board discovery and sessions: which board is where, and whether its session is open.

A board is found by DISCOVER (broadcast, or its configured address) and binds its address with
ANNOUNCE; SESSION_START opens its session and SESSION_ACK confirms it. Both are retried every
retry_period until the board answers. An open session is kept alive with HEARTBEATs, marked
silent (FAULT_COMMS) after silence_timeout without STATUS and re-opened after
resession_timeout (the board may have closed it, or rebooted). Every datagram is routed here
first: what is not a board's STATUS is acted on or counted by cause, never dropped silently.
"""

from __future__ import annotations

import random
import time
from typing import Any

from jimi_driver.board_io import Received
from jimi_driver.board_link import BoardLink
from jimi_driver.core_state import CoreState
from jimi_driver.errors import DecodeError
from jimi_hardware import protocol as proto


class Sessions:
    """The address book and session duties of every configured board."""

    def __init__(self, state: CoreState, codec: Any) -> None:
        """Work on the core's shared state, decoding with `codec`; no board is bound yet."""
        self.state = state
        self.codec = codec
        self.by_id = {link.config.board_id: link for link in state.links.values()}
        self.by_addr: dict[tuple[str, int], BoardLink] = {}
        self._rng = random.Random()
        self._last_heartbeat = 0.0
        self._last_retry = 0.0

    def all_open(self) -> bool:
        """Every board has an open session."""
        return all(link.session_open for link in self.state.links.values())

    def route(self, data: bytes, sender: tuple[str, int], received: float) -> Received | None:
        """Decode one datagram and act on it; a board's STATUS is returned, not acted on."""
        link = self.by_addr.get(sender)
        try:
            packet = self.codec.decode(data)
        except DecodeError as err:
            if link is not None:
                link.drops[err.reason] += 1
            elif self._expected_sender(sender):
                self.state.decode_errors[err.reason] += 1
            else:
                self.state.unknown_senders[sender[0]] += 1
            return None
        if isinstance(packet, proto.Status):
            if link is None:
                self.state.unknown_senders[sender[0]] += 1
                return None
            return Received(link, packet, received)
        if isinstance(packet, proto.Announce):
            self._on_announce(packet, sender)
        elif isinstance(packet, proto.SessionAck):
            self._on_ack(packet, sender)
        elif link is None:
            self.state.unknown_senders[sender[0]] += 1
        elif not isinstance(packet, proto.Heartbeat):
            link.drops[f'unexpected {type(packet).__name__}'] += 1
        return None

    def retry(self, now: float, force: bool = False) -> None:
        """DISCOVER or SESSION_START to every board without a session, every retry_period."""
        if not force and now - self._last_retry < self.state.settings.retry_period:
            return
        self._last_retry = now
        for link in self.state.links.values():
            if link.session_open:
                continue
            cfg = link.config
            if link.announce is None or link.address is None:
                target = (cfg.address or self.state.settings.discovery_address, cfg.port)
                self.state.sock.send_raw(
                    proto.Discover(self._rng.getrandbits(32), cfg.board_id), target
                )
            else:
                if link.session_id == 0:
                    link.session_id = self._rng.randrange(1, 1 << 32)
                start = proto.SessionStart(
                    cfg.board_id,
                    link.session_id,
                    cfg.status_rate_hz,
                    cfg.board_command_timeout_ms,
                    cfg.max_current,
                    cfg.max_duty,
                    cfg.max_voltage,
                    self.state.settings.overvoltage,
                    cfg.session_timeout_ms,
                )
                self.state.sock.send(link, start)

    def housekeeping(self, now: float) -> None:
        """Silence, re-session, heartbeat and retry duties at monotonic time `now` [s]."""
        s = self.state.settings
        with self.state.lock:
            for link in self.state.links.values():
                silent_for = now - link.last_status
                if link.session_open and not link.silent and silent_for > s.silence_timeout:
                    link.silent = True
                    link.silences += 1
                    link.note_fault(proto.Fault.COMMS, f'silent for > {s.silence_timeout:g} s')
                if link.session_open and silent_for > s.resession_timeout:
                    link.session_open = False  # re-open (board may have closed or rebooted)
                    link.drops['session re-opened after silence'] += 1
                    if link.routine is not None:
                        link.routine.fail(f'session lost during {link.routine.NAME}')
                        link.routine_done.set()
            if now - self._last_heartbeat >= s.heartbeat_period:
                self._last_heartbeat = now
                for link in self.state.links.values():
                    if link.session_open:
                        link.heartbeat_sequence = (link.heartbeat_sequence + 1) & 0xFFFFFFFF
                        self.state.sock.send(
                            link,
                            proto.Heartbeat(
                                link.config.board_id,
                                link.session_id,
                                link.heartbeat_sequence,
                                int(now * 1e6),
                            ),
                        )
            self.retry(now)

    def _expected_sender(self, sender: tuple[str, int]) -> bool:
        return any(
            (link.config.address or '') in ('', sender[0]) and link.config.port == sender[1]
            for link in self.state.links.values()
        )

    def _on_announce(self, packet: proto.Announce, sender: tuple[str, int]) -> None:
        link = self.by_id.get(packet.board_id)
        if link is None:
            self.state.unknown_senders[f'announce of unknown board {packet.board_id}'] += 1
            return
        cfg = link.config
        if cfg.address and cfg.address != sender[0]:
            self.state.unknown_senders[f'board {packet.board_id} announced from {sender[0]}'] += 1
            return
        if packet.rotor_counts_per_rev != cfg.counts_per_rev:
            link.drops['announce: encoder resolution mismatch'] += 1
            link.note_fault(
                proto.Fault.ENCODER,
                f'board reports {packet.rotor_counts_per_rev} counts/rev, configured '
                f'{cfg.counts_per_rev}',
            )
            return
        with self.state.lock:
            if link.address is not None and link.address != sender:
                self.by_addr.pop(link.address, None)
            link.address = sender
            link.announce = packet
            self.by_addr[sender] = link

    def _on_ack(self, packet: proto.SessionAck, sender: tuple[str, int]) -> None:
        link = self.by_addr.get(sender)
        if link is None or packet.board_id != link.config.board_id:
            self.state.unknown_senders[sender[0]] += 1
            return
        if packet.session_id != link.session_id:
            link.drops['ack of another session'] += 1
            return
        if packet.status != proto.AckStatus.OK:
            link.drops[f'session refused: {proto.AckStatus(packet.status).name}'] += 1
            link.note_fault(proto.Fault.COMMS, f'session refused ({packet.status})')
            return
        with self.state.lock:
            if not link.session_open:
                link.session_open = True
                link.sessions_opened += 1
                link.seq.reset()
                link.clock.reset()
                link.last_status = time.monotonic()
                link.silent = True
