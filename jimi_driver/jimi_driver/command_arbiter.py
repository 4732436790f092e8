"""What each board is sent, and when: the latest command through the board's safety layer.

On every STATUS the I/O thread answers with one COMMAND: the running routine's duty, else the
`SafetyLayer`'s decision on the latest controller command (stored by `set_command`, pulled
from `command_source`, or sent at once by `push_command` with command_push). E-stop and
disarm send the safe output at once from the caller's thread, not at the next STATUS, so
every safety decision reaches the board within one status period. All of it runs under the
core's lock: a decision and the COMMAND it sends are never interleaved with another's.
"""

from __future__ import annotations

from collections.abc import Callable
import time

from jimi_driver.board_link import BoardLink, BoardSample
from jimi_driver.core_state import CoreState
from jimi_driver.routines import routine_duty
from jimi_hardware import protocol as proto
from jimi_hardware.safety import CommandRequest, Feedback


class CommandArbiter:
    """The commands of every board: stored, decided on and sent."""

    def __init__(self, state: CoreState) -> None:
        """Work on the core's shared state; no command source yet."""
        self.state = state
        # Optional pull of the latest command of a board, called by the I/O thread right before
        # each decision: (name, node time [s]) -> a new CommandRequest or None.
        self.command_source: Callable[[str, float], CommandRequest | None] | None = None

    # -- operator / controller inputs (any thread) -------------------------------------------

    def set_command(self, name: str, command: CommandRequest) -> bool:
        """Store the latest command of a board; False if the name is unknown (counted)."""
        link = self._known(name)
        if link is None:
            return False
        link.command = command
        link.commands_received += 1
        return True

    def push_command(self, name: str, command: CommandRequest, node_now: float) -> bool:
        """Store a board's latest command and send it now; False if the name is unknown.

        The command goes through the safety layer on the latest STATUS (an unknown name is
        counted). Its COMMAND names the STATUS the command answers (command_push).
        """
        link = self._known(name)
        if link is None:
            return False
        with self.state.lock:
            link.command = command
            link.commands_received += 1
            if link.last is not None and link.session_open and not link.routine_running:
                self.decide_and_send(link, link.last, node_now)
                link.pushed = True
        return True

    def set_estop(self, active: bool) -> None:
        """E-stop every board; the safe output is sent immediately, not at the next STATUS."""
        with self.state.lock:
            for link in self.state.links.values():
                link.safety.set_estop(active)
                if active:
                    if link.routine is not None:
                        link.routine.fail(f'e-stop during {link.routine.NAME}')
                    self.send_safe(link)

    def arm(self, enable: bool) -> tuple[bool, str]:
        """Arm or disarm every board; disarm sends the safe output at once."""
        with self.state.lock:
            messages = []
            ok = True
            for name, link in self.state.links.items():
                success, message = link.safety.arm(enable, link.calibrated)
                ok &= success
                messages.append(f'{name}: {message}')
                if not enable:
                    self.send_safe(link)
            if enable and not ok:  # all or nothing: never leave one joint armed alone
                for link in self.state.links.values():
                    link.safety.arm(False, link.calibrated)
            return ok, '; '.join(messages)

    def _known(self, name: str) -> BoardLink | None:
        link = self.state.links.get(name)
        if link is None:
            self.state.unknown_senders[f'command for unknown actuator {name!r}'] += 1
        return link

    # -- the answer to each STATUS (I/O thread, lock held) -----------------------------------

    def answer(
        self,
        link: BoardLink,
        sample: BoardSample,
        rotor_raw: float,
        hypo_raw: float,
        node_now: float,
    ) -> None:
        """Decide and send this period's command (called with the lock held)."""
        duty = routine_duty(link, sample, rotor_raw, hypo_raw, self.state.settings.overvoltage)
        if duty is not None:
            self.send_command(link, proto.Mode.DUTY, duty, _limits(link), sample.sequence)
            return
        if self.command_source is not None:
            pulled = self.command_source(link.config.name, node_now)
            if pulled is not None:
                link.command = pulled
                link.commands_received += 1
        # command_push: when the previous STATUS was answered by a push, the board has its
        # command; this STATUS's answer comes the same way. A safe decision (timeout, fault,
        # e-stop) is sent at once all the same.
        answered, link.pushed = link.pushed and self.state.settings.command_push, False
        sample.fault_flags |= self.decide_and_send(link, sample, node_now, unless_ok=answered)

    def decide_and_send(
        self, link: BoardLink, sample: BoardSample, node_now: float, unless_ok: bool = False
    ) -> int:
        """Send the safety decision on the latest command and sample (lock held); its faults.

        `unless_ok`: send only a safe decision (the board already has the command).
        """
        decision = link.safety.decide(
            node_now,
            link.command,
            Feedback(sample.joint_angle, sample.bus_voltage, sample.motor_current),
            time.monotonic(),
        )
        board_faults = sample.fault_flags
        if decision.faults or board_faults:
            bits = decision.faults | board_faults
            if bits != link.last_fault_flags:
                link.note_fault(bits, decision.reason or 'reported by the board')
        link.last_reason = decision.reason
        if decision.safe:
            link.safe_outputs += 1
        elif unless_ok:
            return decision.faults
        answers = sample.sequence  # pull: the STATUS whose receipt sent it
        if self.state.settings.command_push:  # push: the STATUS the controller's command answers
            answers = link.command.status_sequence if link.command is not None else 0
        self.send_command(
            link,
            decision.mode,
            decision.setpoint,
            (decision.max_current, decision.max_duty, decision.max_voltage),
            answers,
        )
        return decision.faults

    # -- sending -----------------------------------------------------------------------------

    def send_command(
        self,
        link: BoardLink,
        mode: int,
        setpoint: float,
        limits: tuple[float, float, float],
        status_sequence: int = 0,
    ) -> None:
        """Send one COMMAND (the next command sequence) with these limits [A, -, V]."""
        link.command_sequence = (link.command_sequence + 1) & 0xFFFFFFFF
        max_current, max_duty, max_voltage = limits
        self.state.sock.send(
            link,
            proto.Command(
                link.config.board_id,
                link.session_id,
                link.command_sequence,
                mode,
                setpoint,
                max_current,
                max_duty,
                max_voltage,
                status_sequence,
            ),
        )
        link.commands_sent += 1

    def send_safe(self, link: BoardLink) -> None:
        """Send the safe output (DISABLED, zero) to a board with an open session."""
        if link.session_open:
            self.send_command(link, proto.Mode.DISABLED, 0.0, _limits(link))
            link.safe_outputs += 1


def _limits(link: BoardLink) -> tuple[float, float, float]:
    """The board's configured output limits: max current [A], duty [-], voltage [V]."""
    cfg = link.config
    return cfg.max_current, cfg.max_duty, cfg.max_voltage
