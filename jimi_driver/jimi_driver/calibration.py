"""Encoder calibration routine for incremental encoders (thesis 8.4.4), as a pure state machine.

At every power-up the rotor and hypocycloid encoders count from an arbitrary zero. The routine
finds, per board:

1. SPRING: the hypocycloid angle of zero spring torque. With the output stage at zero duty and
   the joint unloaded (robot hung in its stand), the backdrivable HypoSEA relaxes to zero
   torque; once the hypocycloid angle has stayed within `settle_tolerance` for `settle_time`,
   its mean is the spring zero.
2. HOMING: the joint offset. A small duty drives the joint towards its mechanical reference
   stop (`reference_direction`); when the joint angle has moved less than `stall_tolerance`
   over `stall_time`, the joint is at the stop and the offset is
   `reference_angle - raw joint angle`, where the raw joint angle uses (4.31) with the spring
   deflection measured against the zero found in step 1 (the spring is loaded at the stop).
   A stopped joint is only a stall at the stop while the board applies the homing duty (a
   board whose command watchdog cut the output, e.g. because the host stalled, stops the joint
   anywhere) and while that duty loads the spring towards the stop by at least
   `stall_min_deflection`; any other sample restarts the stall window.
3. RELEASE: zero duty again; the result is ready.

Inputs are raw angles with the encoder directions applied [rad]; the output is a duty per step.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
import enum
import math

from jimi_driver.errors import CalibrationError, ConfigError


class Phase(enum.Enum):
    """Where the routine is."""

    SPRING = 'spring'
    HOMING = 'homing'
    DONE = 'done'
    FAILED = 'failed'


@dataclass(frozen=True)
class CalibrationSettings:
    """Tuning of the routine (units beside each field)."""

    settle_time: float = 0.5  # [s] window over which the spring must be at rest
    settle_tolerance: float = 2e-3  # [rad] max - min of theta_e over that window
    homing_duty: float = 0.08  # |duty| driving towards the stop [-]
    stall_time: float = 0.3  # [s] window over which the joint must not move
    stall_tolerance: float = 2e-3  # [rad] max - min of theta_j over that window
    # [rad] spring deflection towards the stop that proves the joint presses it (the emulated
    # HypoSEA deflects ~0.09 rad under the default homing duty)
    stall_min_deflection: float = 0.01
    duty_tolerance: float = 0.2  # applied duty within this fraction of the commanded one [-]
    timeout: float = 20.0  # [s] for the whole routine

    def __post_init__(self) -> None:
        """Refuse settings outside their range, naming the value."""
        checks = {
            'settle_time': (self.settle_time, 0.01, 60.0),
            'settle_tolerance': (self.settle_tolerance, 1e-6, 0.5),
            'homing_duty': (self.homing_duty, 1e-3, 0.5),
            'stall_time': (self.stall_time, 0.01, 60.0),
            'stall_tolerance': (self.stall_tolerance, 1e-6, 0.5),
            'stall_min_deflection': (self.stall_min_deflection, 0.0, 0.5),
            'duty_tolerance': (self.duty_tolerance, 0.01, 1.0),
            'timeout': (self.timeout, 0.1, 600.0),
        }
        for name, (value, low, high) in checks.items():
            if not low <= value <= high:
                raise ConfigError(
                    f'calibration {name} = {value} is out of range: allowed [{low:g}, {high:g}]'
                )


@dataclass(frozen=True)
class CalibrationResult:
    """Outcome for one board."""

    spring_zero: float  # hypocycloid angle at zero torque [rad] (direction applied)
    joint_offset: float  # [rad], added to the raw joint angle
    board_time: float  # board clock at the end [s]


class SampleWindow:
    """(time, value) samples over the last `span` seconds."""

    def __init__(self, span: float) -> None:
        self.span = span
        self.items: deque[tuple[float, float]] = deque()
        self._dropped = False  # a sample aged out: the window has covered its whole span

    def add(self, t: float, v: float) -> None:
        """Append a sample at t [s]; drop those older than the span."""
        self.items.append((t, v))
        while self.items and self.items[0][0] < t - self.span:
            self.items.popleft()
            self._dropped = True

    def clear(self) -> None:
        """Forget every sample."""
        self.items.clear()
        self._dropped = False

    def full(self, t: float) -> bool:
        """The samples cover the whole span at t [s]."""
        # (the age test alone can miss by one sample period: the sample span old is dropped)
        return bool(self.items) and (self._dropped or t - self.items[0][0] >= self.span * 0.999)

    def spread(self) -> float:
        """The largest minus the smallest value."""
        values = [v for _, v in self.items]
        return max(values) - min(values)

    def mean(self) -> float:
        """Mean of the values."""
        return sum(v for _, v in self.items) / len(self.items)


class CalibrationRoutine:
    """One board's routine. Feed it every status sample with `step`; send the duty it returns."""

    NAME = 'calibration'  # in the driver's messages (e-stop during ...)

    def __init__(
        self,
        G_er: float,
        G_je: float,
        reference_angle: float,
        reference_direction: int,
        rotor_direction: int,
        settings: CalibrationSettings | None = None,
    ) -> None:
        """Gear ratios [-] (4.19), reference stop angle [rad] and directions (+1/-1)."""
        if reference_direction not in (1, -1) or rotor_direction not in (1, -1):
            raise ConfigError(
                f'reference_direction = {reference_direction}, rotor_direction = '
                f'{rotor_direction}: allowed +1 or -1'
            )
        self.G_er, self.G_je = G_er, G_je
        self.reference_angle = reference_angle
        self.reference_direction = reference_direction
        self.rotor_direction = rotor_direction
        self.settings = settings or CalibrationSettings()
        self.phase = Phase.SPRING
        self.error = ''
        self.result: CalibrationResult | None = None
        self._start: float | None = None
        self._spring = SampleWindow(self.settings.settle_time)
        self._joint = SampleWindow(self.settings.stall_time)
        self._spring_zero = math.nan
        self._not_stalled = ''  # why the last HOMING sample could not count as a stall

    @property
    def finished(self) -> bool:
        """DONE or FAILED."""
        return self.phase in (Phase.DONE, Phase.FAILED)

    def fail(self, reason: str) -> None:
        """Abort (e-stop, comms loss, ...); the routine then commands zero duty."""
        if not self.finished:
            self.phase = Phase.FAILED
            self.error = reason

    def raise_if_failed(self) -> None:
        """Raise CalibrationError with the reason if the routine failed."""
        if self.phase is Phase.FAILED:
            raise CalibrationError(self.error)

    def step(
        self,
        board_time: float,
        rotor_raw: float,
        hypo_raw: float,
        applied_duty: float | None = None,
    ) -> float:
        """Advance with one sample; returns the duty to command [-].

        board_time [s]; raw angles [rad]; applied_duty [-] is what the board reports it applied
        for this sample (None: a board that does not report it, the duty is assumed applied).
        """
        s = self.settings
        if self._start is None:
            self._start = board_time
        if self.finished:
            return 0.0
        if board_time - self._start > s.timeout:
            why = f'; last sample: {self._not_stalled}' if self._not_stalled else ''
            self.fail(
                f'timeout: not finished within {s.timeout:g} s (phase {self.phase.value}{why})'
            )
            return 0.0
        if self.phase is Phase.SPRING:
            self._spring.add(board_time, hypo_raw)
            if self._spring.full(board_time) and self._spring.spread() <= s.settle_tolerance:
                self._spring_zero = self._spring.mean()
                self.phase = Phase.HOMING
            return 0.0
        # HOMING: joint angle with the spring deflection measured against its zero (4.31)
        homing = s.homing_duty * self.reference_direction * self.rotor_direction
        theta_e = hypo_raw - self._spring_zero
        raw_joint = (rotor_raw / self.G_er - theta_e) / self.G_je
        pushing = applied_duty is None or abs(applied_duty - homing) <= s.duty_tolerance * abs(
            homing
        )
        pressed = theta_e * self.reference_direction >= s.stall_min_deflection
        if not (pushing and pressed):
            self._joint.clear()  # this sample says nothing about the stop
            self._not_stalled = (
                f'board applied duty {applied_duty:.3f}, commanded {homing:.3f}'
                if not pushing
                else f'spring deflection {theta_e:.4f} rad, needs >= {s.stall_min_deflection:g}'
                ' rad towards the stop'
            )
            return homing
        self._not_stalled = ''
        self._joint.add(board_time, raw_joint)
        if self._joint.full(board_time) and self._joint.spread() <= s.stall_tolerance:
            self.result = CalibrationResult(
                spring_zero=self._spring_zero,
                joint_offset=self.reference_angle - self._joint.mean(),
                board_time=board_time,
            )
            self.phase = Phase.DONE
            return 0.0
        return homing
