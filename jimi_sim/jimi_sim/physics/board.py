"""What a motor board does with an ActuatorCommand: gate it, run its loop, output a duty.

The gate is the driver's own `jimi_hardware.safety.SafetyLayer` (same e-stop, arming, command
timeout, limits and over-voltage trip as `motor_board_driver`), so the topic-level swap has
the driver's semantics by construction. Modes (jimi_msgs/ActuatorCommand):
- MODE_DISABLED: zero duty; MODE_DUTY: duty; MODE_VOLTAGE: duty = v / v_bus (4.29);
- MODE_CURRENT: the board current loop, v = R i* + K_T thetadot_r + K_p (i* - i) (4.28 with
  a proportional correction), duty = v / v_bus;
- MODE_JOINT_TORQUE: the HypoSEA torque loop of 4.25-4.27 run here (the real driver refuses
  it; the simulator honours it so a controller can command torques directly): invert (4.4)
  for theta_e*, theta_r* = G_er (G_je theta_j + theta_e*) (4.25), PD + feed-forward motor
  torque (4.26), i* = tau_m / K_T (4.27), then the current loop under the current limit.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

from jimi_description.hyposea import SpringTable
from jimi_description.params import HypoSeaParams
from jimi_hardware.protocol import Mode
from jimi_hardware.safety import CommandRequest, Decision, Feedback, SafetyLayer, SafetyLimits
from jimi_sim.physics.types import ActuatorTruth

MODE_JOINT_TORQUE = 4  # jimi_msgs/ActuatorCommand.MODE_JOINT_TORQUE


@dataclass(frozen=True)
class BoardGains:
    """Loop gains of the emulated board."""

    current_kp: float = 2.0  # current loop proportional gain [V/A]
    rotor_kp: float = 0.5  # torque loop rotor-angle P gain (4.26) [N m/rad]
    rotor_kd: float = 0.01  # torque loop rotor-velocity D gain (4.26) [N m s/rad]


@dataclass(frozen=True)
class BoardOutput:
    """One board decision: the duty applied and why."""

    duty: float  # [-1, 1]
    mode: int  # the ActuatorCommand MODE_* executed (0 when the safe output is applied)
    faults: int  # FAULT_* bits (jimi_msgs/ActuatorState)
    reason: str  # '' when the command passed unchanged


class BoardFirmware:
    """One emulated motor board of one HypoSEA."""

    def __init__(
        self,
        params: HypoSeaParams,
        command_timeout: float = 0.05,
        clamp: bool = False,
        gains: BoardGains | None = None,
        armed: bool = True,
    ) -> None:
        """A board with the driver's default limits taken from the actuator description."""
        self.params = params
        self.gains = gains or BoardGains()
        self.limits = SafetyLimits(
            max_current=params.max_current,
            max_duty=1.0,
            max_voltage=params.max_voltage,
            overvoltage=params.max_voltage,
            overvoltage_hysteresis=2.0,
            joint_min=-math.pi,
            joint_max=math.pi,
            wiring_limit=math.inf,
            command_timeout=command_timeout,
            rotor_direction=1,
            clamp=clamp,
        )
        self.safety = SafetyLayer(self.limits, allow_uncalibrated=True)
        if armed:
            self.safety.arm(True, calibrated=True)
        self.table = SpringTable(params)
        self.command: CommandRequest | None = None
        self.last = BoardOutput(0.0, 0, 0, '')

    def set_command(self, command: CommandRequest) -> None:
        """Latch the newest command (its `received` is the node-clock time of arrival [s])."""
        self.command = command

    def _torque_to_current(self, command: CommandRequest, s: ActuatorTruth) -> CommandRequest:
        """The torque loop (4.25-4.27): desired joint torque [N m] -> motor current [A]."""
        p, g = self.params, self.gains
        tau_e = command.setpoint / p.G_je
        th_e = float(self.table.deflection(tau_e))
        th_r = p.G_er * (p.G_je * s.joint_angle + th_e)  # (4.25)
        w_r = p.G_er * p.G_je * s.joint_velocity
        tau_m = g.rotor_kp * (th_r - s.rotor_angle) + g.rotor_kd * (w_r - s.rotor_velocity)
        tau_m += tau_e / p.G_er  # feed-forward (4.26)
        current = tau_m / p.K_T  # (4.27)
        bound = self.limits.max_current
        if command.max_current > 0.0:
            bound = min(bound, command.max_current)
        current = max(-bound, min(bound, current))
        return CommandRequest(
            Mode.CURRENT,
            current,
            command.max_current,
            command.max_duty,
            command.max_voltage,
            command.received,
        )

    def update(self, now: float, s: ActuatorTruth) -> BoardOutput:
        """The duty for the next period given the board's measurements `s` at `now` [s]."""
        command = self.command
        executing = command.mode if command is not None else Mode.DISABLED
        if command is not None and command.mode == MODE_JOINT_TORQUE:
            command = self._torque_to_current(command, s)
        fb = Feedback(s.joint_angle, s.bus_voltage, s.motor_current)
        decision: Decision = self.safety.decide(now, command, fb)
        duty = self._duty(decision, s)
        mode = Mode.DISABLED if decision.safe else executing
        self.last = BoardOutput(duty, mode, int(decision.faults), decision.reason)
        return self.last

    def _duty(self, d: Decision, s: ActuatorTruth) -> float:
        if d.safe or s.bus_voltage <= 0.0:
            return 0.0
        p = self.params
        if d.mode == Mode.DUTY:
            duty = d.setpoint
        elif d.mode == Mode.VOLTAGE:
            duty = d.setpoint / s.bus_voltage
        else:  # CURRENT
            i_ref = max(-d.max_current, min(d.max_current, d.setpoint))
            v = p.R_m * i_ref + p.K_T * s.rotor_velocity
            v += self.gains.current_kp * (i_ref - s.motor_current)
            v = max(-d.max_voltage, min(d.max_voltage, v))
            duty = v / s.bus_voltage
        return max(-d.max_duty, min(d.max_duty, duty))
