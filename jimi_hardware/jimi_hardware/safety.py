"""The driver's safety layer: decides, for every status sample, what a board may be sent.

Pure (no rclpy, no sockets); time is float seconds of the node clock. One `SafetyLayer` per
board. Every call of `decide` returns either the controller's command (possibly clamped, if the
limit policy is 'clamp') or the safe output (mode DISABLED, zero duty) together with the
fault bits (jimi_msgs/ActuatorState FAULT_*) and a human-readable reason for diagnostics.

Checks, in order (the first that trips gives the reason; all tripped bits are reported):
  e-stop (latched by the `estop` topic)            -> FAULT_ESTOP
  disarmed (not armed via ~/arm, or a latched fault) -> FAULT_DISARMED
  bus over-voltage (regeneration, thesis 4.6.4)     -> FAULT_OVERVOLTAGE, latched disarm
  measured |motor current| above max_current        -> FAULT_OVERCURRENT, latched disarm
  wiring guard: |theta_j| beyond wiring_limit (8.1) -> FAULT_JOINT_LIMIT, latched disarm
  no command / command older than command_timeout   -> FAULT_COMMAND_TIMEOUT
  mode the board cannot execute (JOINT_TORQUE)      -> FAULT_LIMIT
  joint range: outside [joint_min, joint_max] and the command drives further out
                                                    -> FAULT_JOINT_LIMIT
  |setpoint| above the duty / voltage / current limit -> FAULT_LIMIT (zeroed, or clamped)

A latched disarm stays until `arm(True)` succeeds; `arm` refuses while the cause persists
(bus voltage still above the threshold, uncalibrated board unless allowed).
"""

from __future__ import annotations

from dataclasses import dataclass
import math

from jimi_hardware.board_config import BOARD_RATED_VOLTAGE
from jimi_hardware.errors import ConfigError
from jimi_hardware.protocol import Fault, Mode

MODE_JOINT_TORQUE = 4
"""jimi_msgs/ActuatorCommand.MODE_JOINT_TORQUE: not a board mode (the torque loop is upstream)."""

# Plain ints on the 1 kHz path (IntFlag arithmetic costs microseconds per operation).
_ESTOP = int(Fault.ESTOP)
_DISARMED = int(Fault.DISARMED)
_OVERVOLTAGE = int(Fault.OVERVOLTAGE)
_OVERCURRENT = int(Fault.OVERCURRENT)
_JOINT_LIMIT = int(Fault.JOINT_LIMIT)
_TIMEOUT = int(Fault.COMMAND_TIMEOUT)
_LIMIT = int(Fault.LIMIT)
_DISABLED = int(Mode.DISABLED)
_BOARD_MODES = {int(Mode.DUTY): 'duty', int(Mode.VOLTAGE): 'voltage', int(Mode.CURRENT): 'current'}
_UNITS = {int(Mode.DUTY): '', int(Mode.VOLTAGE): ' V', int(Mode.CURRENT): ' A'}


@dataclass(frozen=True)
class SafetyLimits:
    """Limits of one board (units beside each field)."""

    max_current: float  # [A], > 0
    max_duty: float  # [0, 1]
    max_voltage: float  # [V], > 0
    overvoltage: float  # bus voltage trip [V], > 0 (regeneration, 4.6.4)
    overvoltage_hysteresis: float  # re-arm allowed below overvoltage - this [V], >= 0
    joint_min: float  # [rad]
    joint_max: float  # [rad]
    wiring_limit: float  # [rad], inf = no guard
    command_timeout: float  # [s], > 0
    rotor_direction: int  # +1/-1: a positive setpoint moves theta_j in this direction
    clamp: bool = False  # True: clamp over-limit setpoints; False: refuse them (zero duty)
    overcurrent_factor: float = 1.25  # trip at this x max_current (measured) [-], >= 1

    def __post_init__(self) -> None:
        """Refuse impossible limits, naming the value and the allowed range."""
        checks = {
            'max_current': (self.max_current, 1e-3, 500.0),
            'max_duty': (self.max_duty, 0.0, 1.0),
            'max_voltage': (self.max_voltage, 1e-3, BOARD_RATED_VOLTAGE),
            'overvoltage': (self.overvoltage, 1.0, BOARD_RATED_VOLTAGE),
            'overvoltage_hysteresis': (self.overvoltage_hysteresis, 0.0, 20.0),
            'command_timeout': (self.command_timeout, 1e-4, 10.0),
            'overcurrent_factor': (self.overcurrent_factor, 1.0, 10.0),
        }
        for name, (value, low, high) in checks.items():
            if not low <= value <= high:
                raise ConfigError(f'{name} = {value} is out of range: allowed [{low:g}, {high:g}]')
        if not self.joint_min < self.joint_max:
            raise ConfigError(
                f'joint_min = {self.joint_min} must be < joint_max = {self.joint_max}'
            )
        if self.rotor_direction not in (1, -1):
            raise ConfigError(f'rotor_direction = {self.rotor_direction}: allowed +1 or -1')


@dataclass(frozen=True)
class CommandRequest:
    """A controller command as the driver received it."""

    mode: int  # ActuatorCommand MODE_*
    setpoint: float  # unit per mode: duty [-], voltage [V], current [A]
    max_current: float = 0.0  # [A], 0 = board default
    max_duty: float = 0.0  # [0, 1], 0 = board default
    max_voltage: float = 0.0  # [V], 0 = board default
    received: float = 0.0  # node clock at receipt [s]
    received_wall: float = math.nan  # time.monotonic() at receipt [s]; NaN = not known
    status_sequence: int = 0  # the STATUS the controller's command answers (0 = none)


@dataclass(frozen=True)
class Feedback:
    """What the latest status sample says (after conversion to SI)."""

    joint_angle: float  # theta_j [rad]
    bus_voltage: float  # [V]
    motor_current: float  # [A]


@dataclass(frozen=True)
class Decision:
    """What to send to the board now."""

    mode: int  # protocol Mode
    setpoint: float
    max_current: float  # [A]
    max_duty: float  # [0, 1]
    max_voltage: float  # [V]
    faults: int  # FAULT_* bits raised by the driver
    reason: str  # '' when the command passed unchanged

    @property
    def safe(self) -> bool:
        """The output is the safe one (zero duty)."""
        return self.mode == Mode.DISABLED


class SafetyLayer:
    """Per-board command gate. Not thread-safe by itself: the driver serializes calls."""

    def __init__(self, limits: SafetyLimits, allow_uncalibrated: bool = False) -> None:
        """Start disarmed, not e-stopped."""
        self.limits = limits
        self.allow_uncalibrated = allow_uncalibrated
        self.armed = False
        self.estop = False
        self.latched = 0  # FAULT_* bits that disarmed the board and must be cleared by arm()
        self.latched_reason = ''
        self.last_bus_voltage = math.nan  # [V]
        self.trips: dict[str, int] = {}  # reason keyword -> count of decisions it gave

    # -- operator inputs ---------------------------------------------------------------------

    def set_estop(self, active: bool) -> None:
        """E-stop on (latched until set False) or off; off does not re-arm."""
        self.estop = active
        if active:
            self.armed = False

    def arm(self, enable: bool, calibrated: bool) -> tuple[bool, str]:
        """Arm or disarm; returns (success, message). Arming clears latched faults if allowed."""
        if not enable:
            self.armed = False
            return True, 'disarmed'
        if self.estop:
            return False, 'refused: e-stop is active'
        if not calibrated and not self.allow_uncalibrated:
            return (
                False,
                'refused: board is not calibrated (run ~/calibrate or allow_uncalibrated)',
            )
        lim = self.limits
        if self.last_bus_voltage > lim.overvoltage - lim.overvoltage_hysteresis:
            return False, (
                f'refused: bus voltage {self.last_bus_voltage:.2f} V is above '
                f'{lim.overvoltage - lim.overvoltage_hysteresis:.2f} V'
            )
        self.latched = 0
        self.latched_reason = ''
        self.armed = True
        return True, 'armed'

    # -- the decision ------------------------------------------------------------------------

    def _safe(self, faults: int, reason: str, key: str) -> Decision:
        """The safe output; `key` (the reason's first word) counts the trip."""
        self.trips[key] = self.trips.get(key, 0) + 1
        lim = self.limits
        return Decision(
            _DISABLED, 0.0, lim.max_current, lim.max_duty, lim.max_voltage, faults, reason
        )

    def _latch(self, bit: int, reason: str) -> None:
        if not self.latched:
            self.latched_reason = reason
        self.latched |= bit
        self.armed = False

    def decide(
        self,
        now: float,
        command: CommandRequest | None,
        fb: Feedback,
        now_wall: float = math.nan,
    ) -> Decision:
        """The output for this status period (see the module docstring for the order).

        A command is stale when it is older than command_timeout on the node clock, or on the
        wall clock (`now_wall` vs `received_wall`, time.monotonic() [s]) when both are given:
        with use_sim_time a paused or stalled /clock must not keep a command fresh.
        """
        lim = self.limits
        self.last_bus_voltage = fb.bus_voltage
        if fb.bus_voltage > lim.overvoltage:
            self._latch(
                _OVERVOLTAGE,
                f'overvoltage: bus {fb.bus_voltage:.2f} V > {lim.overvoltage:.2f} V',
            )
        if abs(fb.motor_current) > lim.max_current * lim.overcurrent_factor:
            self._latch(
                _OVERCURRENT,
                f'overcurrent: |i_m| {abs(fb.motor_current):.2f} A > '
                f'{lim.max_current * lim.overcurrent_factor:.2f} A',
            )
        if abs(fb.joint_angle) > lim.wiring_limit:
            self._latch(
                _JOINT_LIMIT,
                f'wiring guard: |theta_j| {abs(fb.joint_angle):.3f} rad > '
                f'{lim.wiring_limit:.3f} rad',
            )
        if self.estop:
            return self._safe(_ESTOP | self.latched, 'estop: e-stop active', 'estop')
        if not self.armed:
            if self.latched:
                key = self.latched_reason.split(':', 1)[0]
                return self._safe(_DISARMED | self.latched, self.latched_reason, key)
            return self._safe(_DISARMED, 'disarmed: not armed', 'disarmed')
        if command is None:
            return self._safe(_TIMEOUT, 'timeout: no command received', 'timeout')
        age = now - command.received
        wall_age = now_wall - command.received_wall  # NaN unless both are known
        if wall_age > lim.command_timeout and not age > lim.command_timeout:
            return self._safe(
                _TIMEOUT,
                f'timeout: command is {wall_age * 1e3:.1f} ms old on the wall clock > '
                f'{lim.command_timeout * 1e3:.1f} ms (node clock stalled?)',
                'timeout',
            )
        if age > lim.command_timeout:
            return self._safe(
                _TIMEOUT,
                f'timeout: command is {age * 1e3:.1f} ms old > {lim.command_timeout * 1e3:.1f} ms',
                'timeout',
            )
        mode = command.mode
        if mode == _DISABLED:
            return Decision(_DISABLED, 0.0, lim.max_current, lim.max_duty, lim.max_voltage, 0, '')
        if mode not in _BOARD_MODES:
            return self._safe(
                _LIMIT, f'mode: {mode} is not a board mode (DUTY, VOLTAGE, CURRENT)', 'mode'
            )
        if not math.isfinite(command.setpoint):
            return self._safe(_LIMIT, f'setpoint: {command.setpoint} is not finite', 'setpoint')
        direction = math.copysign(1.0, command.setpoint) * lim.rotor_direction
        if command.setpoint != 0.0 and (
            (fb.joint_angle > lim.joint_max and direction > 0)
            or (fb.joint_angle < lim.joint_min and direction < 0)
        ):
            return self._safe(
                _JOINT_LIMIT,
                f'joint range: theta_j {fb.joint_angle:.3f} rad outside '
                f'[{lim.joint_min:.3f}, {lim.joint_max:.3f}] and the command drives outwards',
                'joint range',
            )
        max_current = _tighter(lim.max_current, command.max_current)
        max_duty = _tighter(lim.max_duty, command.max_duty)
        max_voltage = _tighter(lim.max_voltage, command.max_voltage)
        if mode == Mode.DUTY:
            bound = max_duty
        elif mode == Mode.VOLTAGE:
            bound = max_voltage
        else:
            bound = max_current
        setpoint = command.setpoint
        faults = 0
        reason = ''
        if abs(setpoint) > bound:
            unit = _UNITS[mode]
            reason = f'limit: |{_BOARD_MODES[mode]}| {abs(setpoint):.3f}{unit} > {bound:.3f}{unit}'
            if not lim.clamp:
                return self._safe(_LIMIT, reason, 'limit')
            setpoint = math.copysign(bound, setpoint)
            faults = _LIMIT
            self.trips['limit'] = self.trips.get('limit', 0) + 1
        return Decision(mode, setpoint, max_current, max_duty, max_voltage, faults, reason)


def _tighter(own: float, requested: float) -> float:
    """The tighter of the board's limit and a command's (0 or negative = board default)."""
    return min(own, requested) if requested > 0.0 else own
