"""Diagnostics of the driver: level, one-line message and every counter, as text.

One report per board link, and one for the socket (datagrams of no board, the I/O thread).
"""

from __future__ import annotations

from collections import Counter

from jimi_description.params import actuator_summary
from jimi_driver.board_link import BoardLink, BoardReport, DiagnosticLevel
from jimi_hardware.errors import DecodeError

SOCKET_REPORT_ID = 0xFFFF  # board_id of the socket's report (no board has it)


def link_report(name: str, link: BoardLink, now: float) -> BoardReport:
    """The report of one board at monotonic time `now` [s]; the worst condition names it."""
    p50, p99 = link.latency.percentiles(50, 99)
    seq = link.seq
    silent_for = now - link.last_status
    level, message = DiagnosticLevel.OK, 'streaming'
    if not link.session_open:
        level, message = DiagnosticLevel.ERROR, 'no session'
    elif link.silent:
        level, message = DiagnosticLevel.ERROR, f'silent for {silent_for:.3f} s'
    elif link.safety.estop:
        level, message = DiagnosticLevel.WARN, 'e-stop active'
    elif link.safety.latched:
        level, message = (
            DiagnosticLevel.ERROR,
            f'fault latched: {link.safety.latched_reason}',
        )
    elif not link.safety.armed:
        level, message = DiagnosticLevel.WARN, 'disarmed'
    elif link.last_reason:
        level, message = DiagnosticLevel.WARN, link.last_reason
    if not link.calibrated and level == DiagnosticLevel.OK:
        level, message = DiagnosticLevel.WARN, 'uncalibrated'
    values = {
        'session_open': str(link.session_open),
        'armed': str(link.safety.armed),
        'estop': str(link.safety.estop),
        'calibrated': str(link.calibrated),
        'rate_hz': f'{link.rate.rate(now):.1f}',
        'received': str(seq.accepted + seq.duplicates + seq.reordered),
        'published': str(link.published),
        'received_while_inactive': str(link.unpublished),
        'lost': str(seq.lost),
        'loss_percent': f'{100.0 * seq.loss_fraction:.4f}',
        'sequence_gaps': str(seq.gaps),
        'duplicates': str(seq.duplicates),
        'reordered': str(seq.reordered),
        'restarts': str(seq.restarts),
        'crc_failures': str(link.drops.get(DecodeError.CRC, 0)),
        'latency_p50_us': f'{p50 * 1e6:.1f}',
        'latency_p99_us': f'{p99 * 1e6:.1f}',
        'latency_max_us': f'{link.latency.maximum * 1e6:.1f}',
        'silences': str(link.silences),
        'sessions_opened': str(link.sessions_opened),
        'commands_received': str(link.commands_received),
        'commands_sent': str(link.commands_sent),
        'safe_outputs': str(link.safe_outputs),
        'last_fault': link.last_fault,
        'safety_reason': link.last_reason,
        'bus_voltage': f'{link.last.bus_voltage:.2f}' if link.last else 'nan',
        'actuator_params': actuator_summary(link.actuator),
    }
    for key, count in sorted(dict(link.drops).items()):  # copies: the I/O thread writes
        values[f'dropped: {key}'] = str(count)
    for key, count in sorted(dict(link.safety.trips).items()):
        values[f'safe output: {key}'] = str(count)
    address = f'{link.address[0]}:{link.address[1]}' if link.address else ''
    return BoardReport(name, link.config.board_id, address, level, message, values)


def socket_report(
    address: str,
    unknown_senders: Counter[str],
    decode_errors: Counter[str],
    io_thread_policy: str,
    io_error: str,
) -> BoardReport:
    """The socket's report: drops by unknown sender and decode error, the I/O thread's state."""
    senders = dict(unknown_senders)  # copy: the I/O thread writes
    values = {f'unknown sender {k}': str(v) for k, v in sorted(senders.items())}
    values['io_thread'] = io_thread_policy
    values['io_error'] = io_error
    errors = dict(decode_errors)
    values.update({f'decode error {k}': str(v) for k, v in sorted(errors.items())})
    total = sum(senders.values()) + sum(errors.values())
    level, message = (
        (DiagnosticLevel.WARN, f'{total} datagrams dropped from unknown senders')
        if total
        else (DiagnosticLevel.OK, 'ok')
    )
    if io_error:
        level, message = (
            DiagnosticLevel.ERROR,
            f'I/O thread died ({io_error}): boards sent zero duty',
        )
    return BoardReport('socket', SOCKET_REPORT_ID, address, level, message, values)
