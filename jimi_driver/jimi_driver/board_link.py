"""One board's runtime state (BoardLink), its samples in SI (BoardSample) and reports.

`make_links` builds one link per configured board. Every part of the driver core (sessions,
status conversion, command arbitration, routines) reads and writes the same `BoardLink` of a
board, under the core's lock where it says so.
"""

from __future__ import annotations

from collections import Counter, deque
from dataclasses import dataclass, field
from enum import IntEnum
import math
import threading

from jimi_description.params import HypoSeaParams, RobotParams
from jimi_driver.calibration import CalibrationRoutine
from jimi_driver.direction_check import DirectionCheck
from jimi_driver.errors import ConfigError
from jimi_driver.limit_sweep import LimitSweep
from jimi_driver.link_stats import BoardClock, LatencyMeter, RateMeter, SequenceTracker
from jimi_driver.settings import DriverSettings
from jimi_hardware import protocol as proto
from jimi_hardware.board_config import BoardConfig, Calibration
from jimi_hardware.safety import CommandRequest, SafetyLayer, SafetyLimits


@dataclass(slots=True)
class BoardSample:
    """One status packet converted to SI (what the node publishes as ActuatorState)."""

    name: str
    board_id: int
    sequence: int
    board_time: float  # [s]
    stamp: float  # node clock at sampling [s] (board time mapped through the link latency)
    rotor_angle: float  # theta_r [rad]
    rotor_velocity: float  # [rad/s], NaN if not measured
    spring_deflection: float  # theta_e [rad]
    joint_angle: float  # theta_j [rad] (4.31)
    joint_velocity: float  # d theta_j / dt from consecutive samples [rad/s], NaN at first
    spring_torque: float  # tau_ee(theta_e) [N m] (4.4), NaN if uncalibrated
    joint_torque: float  # G_je tau_ee [N m] (4.19), NaN if uncalibrated
    motor_current: float  # [A]
    bus_voltage: float  # [V]
    applied_duty: float  # [-]
    applied_voltage: float  # [V]
    mode: int  # protocol Mode the board executes
    armed: bool  # board output stage enabled
    calibrated: bool
    fault_flags: int  # board faults | driver faults
    received: float  # time.monotonic() at receipt [s] (packet-to-topic latency)


@dataclass
class BoardLink:
    """Runtime state of one board."""

    config: BoardConfig
    actuator: HypoSeaParams
    safety: SafetyLayer
    address: tuple[str, int] | None = None
    announce: proto.Announce | None = None
    session_id: int = 0
    session_open: bool = False
    calibration: Calibration | None = None
    command: CommandRequest | None = None
    command_sequence: int = 0
    heartbeat_sequence: int = 0
    seq: SequenceTracker = field(default_factory=SequenceTracker)
    rate: RateMeter = field(default_factory=RateMeter)
    latency: LatencyMeter = field(default_factory=LatencyMeter)
    clock: BoardClock = field(default_factory=BoardClock)
    drops: Counter[str] = field(default_factory=Counter)
    commands_received: int = 0
    commands_sent: int = 0
    safe_outputs: int = 0
    published: int = 0
    unpublished: int = 0  # accepted while the node was not active
    last_status: float = -math.inf  # monotonic [s]
    silent: bool = True
    silences: int = 0
    sessions_opened: int = 0
    last_fault: str = ''
    last_fault_flags: int = 0
    fault_history: deque[str] = field(default_factory=lambda: deque(maxlen=16))
    last_reason: str = ''
    last: BoardSample | None = None
    pushed: bool = False  # command_push: a command was pushed since the last STATUS
    routine: CalibrationRoutine | DirectionCheck | LimitSweep | None = None  # duty meanwhile
    routine_done: threading.Event = field(default_factory=threading.Event)

    @property
    def calibrated(self) -> bool:
        """A calibration valid for this power-up is loaded."""
        return self.calibration is not None

    @property
    def routine_running(self) -> bool:
        """A calibration, direction check or limit sweep drives the board (no commands)."""
        routine = self.routine
        return routine is not None and not routine.finished

    def note_fault(self, bits: int, text: str) -> None:
        """Record a fault event (a change of the fault word; DISARMED alone is a state)."""
        self.last_fault_flags = bits
        if bits & ~proto.Fault.DISARMED:
            self.last_fault = f'{fault_names(bits)}: {text}'
            self.fault_history.append(self.last_fault)


def make_links(
    boards: dict[str, BoardConfig], robot: RobotParams, settings: DriverSettings
) -> dict[str, BoardLink]:
    """One link per configured board, its safety layer set from its config and the settings.

    Raises ConfigError for a board whose actuator the robot description does not have.
    """
    links = {}
    for name, cfg in boards.items():
        if cfg.actuator not in robot.actuators:
            raise ConfigError(
                f'boards.{name}.actuator = {cfg.actuator!r}: not in the robot description '
                f'(allowed: {sorted(robot.actuators)})'
            )
        act = robot.actuators[cfg.actuator]
        limits = SafetyLimits(
            max_current=cfg.max_current,
            max_duty=cfg.max_duty,
            max_voltage=cfg.max_voltage,
            overvoltage=settings.overvoltage,
            overvoltage_hysteresis=settings.overvoltage_hysteresis,
            joint_min=cfg.joint_min,
            joint_max=cfg.joint_max,
            wiring_limit=cfg.wiring_limit,
            command_timeout=settings.command_timeout,
            rotor_direction=cfg.rotor_direction,
            clamp=settings.limit_policy == 'clamp',
        )
        links[name] = BoardLink(cfg, act, SafetyLayer(limits, settings.allow_uncalibrated))
    return links


class DiagnosticLevel(IntEnum):
    """diagnostic_msgs/DiagnosticStatus levels (the core stays free of ROS imports)."""

    OK = 0
    WARN = 1
    ERROR = 2


@dataclass(frozen=True)
class BoardReport:
    """Diagnostics of one board (converted to DiagnosticStatus by the node)."""

    name: str
    board_id: int
    address: str
    level: int  # a DiagnosticLevel
    message: str
    values: dict[str, str]


def fault_names(bits: int) -> str:
    """'OVERVOLTAGE|ESTOP' for a fault word, '' for none."""
    return '|'.join(f.name or '' for f in proto.Fault if f and bits & f)
