"""Joint range sweep, as a pure state machine: drive the joint to each stop, read its angle.

boards.yaml's `joint_min` / `joint_max` (the soft range the safety layer keeps commands in)
must lie inside the joint's mechanical stops. After the calibration (the joint angle is then
the true one, 4.31), with the robot hung in its harness and the joint free, per board:

1. LOW: a small duty drives the joint towards decreasing angles until it stalls against the
   lower stop: the joint angle moved less than `stall_tolerance` over `stall_time` while the
   board applied that duty and the spring was loaded towards the stop by `stall_min_deflection`
   (the calibration's stall test, calibration.py). Its mean is the lower stop.
2. HIGH: the same towards increasing angles: the upper stop.
3. Then zero duty; `result` holds both stops and the soft range `margin` inside them.

A joint that passes `wiring_limit` (the cables through it, thesis 8.1) before it stalls, or
that does not reach a stop within `travel_timeout`, fails the sweep with the reason, and the
duty goes to zero. The stop on the calibration's side (`reference_direction`) must read
`reference_angle`, where the calibration put it: the result says how far it is off (a
calibration taken against something else than the stop, or a board that slipped since).
Inputs are raw angles with the encoder directions applied [rad], as the calibration's.
"""

from __future__ import annotations

from dataclasses import dataclass
import enum
import math

from jimi_driver.calibration import SampleWindow
from jimi_driver.errors import ConfigError
from jimi_hardware.board_config import Calibration


class SweepPhase(enum.Enum):
    """Where the sweep is."""

    LOW = 'low'
    HIGH = 'high'
    DONE = 'done'
    FAILED = 'failed'


@dataclass(frozen=True)
class SweepSettings:
    """Tuning of the sweep (units beside each field)."""

    duty: float = 0.08  # |duty| driving towards each stop [-] (the calibration's homing duty)
    stall_time: float = 0.3  # [s] window over which the joint must not move
    stall_tolerance: float = 2e-3  # [rad] max - min of theta_j over that window
    stall_min_deflection: float = 0.01  # [rad] spring load towards the stop that proves it
    duty_tolerance: float = 0.2  # applied duty within this fraction of the commanded one [-]
    travel_timeout: float = 15.0  # [s] to reach each stop
    margin: float = 0.05  # soft range inside each stop [rad]

    def __post_init__(self) -> None:
        """Refuse settings outside their range, naming the value."""
        checks = {
            'duty': (self.duty, 1e-3, 0.5),
            'stall_time': (self.stall_time, 0.01, 60.0),
            'stall_tolerance': (self.stall_tolerance, 1e-6, 0.5),
            'stall_min_deflection': (self.stall_min_deflection, 0.0, 0.5),
            'duty_tolerance': (self.duty_tolerance, 0.01, 1.0),
            'travel_timeout': (self.travel_timeout, 0.1, 600.0),
            'margin': (self.margin, 0.0, 1.0),
        }
        for name, (value, low, high) in checks.items():
            if not low <= value <= high:
                raise ConfigError(
                    f'limit sweep {name} = {value} is out of range: allowed [{low:g}, {high:g}]'
                )


@dataclass(frozen=True)
class SweepResult:
    """The stops of one joint and the soft range inside them [rad]."""

    stop_min: float
    stop_max: float
    joint_min: float  # stop_min + margin
    joint_max: float  # stop_max - margin
    reference_error: float  # the calibration side's stop minus reference_angle [rad]


class LimitSweep:
    """One board's sweep. Feed it every status sample with `step`; send the duty it returns."""

    NAME = 'limit sweep'  # in the driver's messages (e-stop during ...)

    def __init__(
        self,
        G_er: float,
        G_je: float,
        calibration: Calibration,
        rotor_direction: int,
        reference_angle: float,
        reference_direction: int,
        wiring_limit: float = math.inf,
        settings: SweepSettings | None = None,
    ) -> None:
        """Gear ratios [-] (4.19), the board's calibration, directions (+1/-1), angles [rad]."""
        if rotor_direction not in (1, -1) or reference_direction not in (1, -1):
            raise ConfigError(
                f'rotor_direction = {rotor_direction}, reference_direction = '
                f'{reference_direction}: allowed +1 or -1'
            )
        self.G_er, self.G_je = G_er, G_je
        self.calibration = calibration
        self.rotor_direction = rotor_direction
        self.reference_angle = reference_angle
        self.reference_direction = reference_direction
        self.wiring_limit = wiring_limit
        self.settings = settings or SweepSettings()
        self.phase = SweepPhase.LOW
        self.error = ''
        self.result: SweepResult | None = None
        self._phase_start: float | None = None
        self._joint = SampleWindow(self.settings.stall_time)
        self._stops: dict[SweepPhase, float] = {}
        self.last_joint_angle = math.nan  # [rad], for the caller's messages

    @property
    def finished(self) -> bool:
        """DONE or FAILED."""
        return self.phase in (SweepPhase.DONE, SweepPhase.FAILED)

    def fail(self, reason: str) -> None:
        """Abort (e-stop, comms loss, ...); the sweep then commands zero duty."""
        if not self.finished:
            self.phase = SweepPhase.FAILED
            self.error = reason

    def joint_angle(self, rotor_raw: float, hypo_raw: float) -> tuple[float, float]:
        """Calibrated (theta_j, theta_e) [rad] from raw angles (4.31, as status_samples.py)."""
        cal = self.calibration
        theta_e = hypo_raw - cal.spring_zero
        theta_r_over_G = rotor_raw / self.G_er + self.G_je * cal.joint_offset
        return (theta_r_over_G - theta_e) / self.G_je, theta_e

    def step(
        self,
        board_time: float,
        rotor_raw: float,
        hypo_raw: float,
        applied_duty: float | None = None,
    ) -> float:
        """Advance with one sample (board time [s], raw angles [rad]); the duty to command."""
        s = self.settings
        if self.finished:
            return 0.0
        if self._phase_start is None:
            self._phase_start = board_time
        theta_j, theta_e = self.joint_angle(rotor_raw, hypo_raw)
        self.last_joint_angle = theta_j
        side = -1 if self.phase is SweepPhase.LOW else 1
        if abs(theta_j) > self.wiring_limit:
            self.fail(
                f'joint at {theta_j:.3f} rad passed its wiring_limit {self.wiring_limit:g} rad '
                f'before a stop on the {self.phase.value} side: no stop there, or the '
                'calibration is wrong'
            )
            return 0.0
        if board_time - self._phase_start > s.travel_timeout:
            self.fail(
                f'no {self.phase.value} stop within {s.travel_timeout:g} s (joint at '
                f'{theta_j:.3f} rad, spring deflection {theta_e:.4f} rad)'
            )
            return 0.0
        duty = s.duty * side * self.rotor_direction
        pushing = applied_duty is None or abs(applied_duty - duty) <= s.duty_tolerance * abs(duty)
        if not (pushing and theta_e * side >= s.stall_min_deflection):
            self._joint.clear()  # this sample says nothing about the stop
            return duty
        self._joint.add(board_time, theta_j)
        if not (self._joint.full(board_time) and self._joint.spread() <= s.stall_tolerance):
            return duty
        self._stops[self.phase] = self._joint.mean()
        self._joint.clear()
        if self.phase is SweepPhase.LOW:
            self.phase, self._phase_start = SweepPhase.HIGH, board_time
            return -duty  # off the lower stop, towards the upper one
        low, high = self._stops[SweepPhase.LOW], self._stops[SweepPhase.HIGH]
        if not high - low > 2.0 * s.margin:
            self.fail(
                f'stops at {low:.3f} and {high:.3f} rad leave no range inside the margin '
                f'{s.margin:g} rad'
            )
            return 0.0
        reference = high if self.reference_direction > 0 else low
        self.result = SweepResult(
            low, high, low + s.margin, high - s.margin, reference - self.reference_angle
        )
        self.phase = SweepPhase.DONE
        return 0.0
