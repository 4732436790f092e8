"""Encoder direction check, as a pure state machine: move the motor a little, read the signs.

A board whose encoder counts against its motor, or a boards.yaml whose hypo_direction is
wrong, gives a joint angle (4.31) that moves the wrong way: the controller then pushes a
joint further out while it believes it brings it back. Before the first calibration on a new
robot (docs/HARDWARE.md), with the robot hung in its harness and the joint free, per board:

1. REST: zero duty for `rest_time`; the mean rotor and hypocycloid angles are the start.
2. PULSE: duty +`duty` (the board's own sign) until the rotor has moved `travel` [rad] or
   `pulse_time` has passed. The largest excursions of both encoders from the start are kept.
3. RETURN: duty -`duty` for as long as the pulse lasted (back near the start), then zero.

Then (`report`): a positive duty must turn the rotor's counts forwards (else the encoder
counts against the motor: swap two motor phases or the encoder's A/B lines; no
rotor_direction can fix it, as it maps the counts and the setpoints alike). While the rotor
drives the joint's inertia through the spring, the spring winds up the way the rotor turns:
theta_e = theta_r / G_er - G_je theta_j grows with theta_r, so the hypocycloid excursion must
have the rotor's sign (else hypo_direction is wrong). Each check needs its signal above
`min_rotor` / `min_deflection`; below, it reports that it could not decide, and why.

Inputs are raw angles with the configured directions applied [rad], as the calibration's.
"""

from __future__ import annotations

from dataclasses import dataclass
import enum
import math

from jimi_driver.errors import ConfigError


class CheckPhase(enum.Enum):
    """Where the check is."""

    REST = 'rest'
    PULSE = 'pulse'
    RETURN = 'return'
    DONE = 'done'
    FAILED = 'failed'


@dataclass(frozen=True)
class DirectionCheckSettings:
    """Tuning of the check (units beside each field)."""

    duty: float = 0.06  # |duty| of the pulse [-]
    rest_time: float = 0.2  # [s]
    pulse_time: float = 0.15  # [s] at most
    travel: float = 1.5  # [rad] of rotor (about 0.09 rad of joint at G_er 17) ends the pulse
    min_rotor: float = 0.05  # [rad] rotor excursion the rotor check needs
    min_deflection: float = 2e-3  # [rad] spring excursion the spring check needs
    timeout: float = 5.0  # [s] for the whole check

    def __post_init__(self) -> None:
        """Refuse settings outside their range, naming the value."""
        checks = {
            'duty': (self.duty, 0.005, 0.3),
            'rest_time': (self.rest_time, 0.01, 5.0),
            'pulse_time': (self.pulse_time, 0.01, 2.0),
            'travel': (self.travel, 0.01, 20.0),
            'min_rotor': (self.min_rotor, 1e-4, 5.0),
            'min_deflection': (self.min_deflection, 1e-5, 0.5),
            'timeout': (self.timeout, 0.1, 60.0),
        }
        for name, (value, low, high) in checks.items():
            if not low <= value <= high:
                raise ConfigError(f'{name} = {value} is out of range: allowed [{low:g}, {high:g}]')


@dataclass(frozen=True)
class DirectionReport:
    """What the check found for one board."""

    rotor_ok: bool | None  # None: could not decide (see message)
    hypo_ok: bool | None
    rotor_counts_moved: float  # rotor excursion in the counts' own sense under +duty [rad]
    spring_excursion: float  # theta_e excursion while the rotor turned [rad]
    message: str

    @property
    def ok(self) -> bool:
        """Both directions confirmed."""
        return bool(self.rotor_ok) and bool(self.hypo_ok)


class DirectionCheck:
    """One board's check. Feed it every status sample with `step`; send the duty it returns."""

    NAME = 'direction check'  # in the driver's messages (e-stop during ...)

    def __init__(self, rotor_direction: int, settings: DirectionCheckSettings | None = None):
        """rotor_direction (+1/-1): the configured sign from rotor counts to theta_r."""
        if rotor_direction not in (1, -1):
            raise ConfigError(f'rotor_direction = {rotor_direction}: allowed +1 or -1')
        self.rotor_direction = rotor_direction
        self.settings = settings or DirectionCheckSettings()
        self.phase = CheckPhase.REST
        self.error = ''
        self.result: DirectionReport | None = None
        self._start: float | None = None
        self._phase_start = 0.0
        self._pulse_length = 0.0
        self._rest: list[tuple[float, float]] = []
        self._origin = (math.nan, math.nan)
        self._rotor_peak = 0.0  # signed excursion of largest magnitude [rad]
        self._spring_peak = 0.0

    @property
    def finished(self) -> bool:
        """DONE or FAILED."""
        return self.phase in (CheckPhase.DONE, CheckPhase.FAILED)

    def fail(self, reason: str) -> None:
        """Abort (e-stop, comms loss, ...); the check then commands zero duty."""
        if not self.finished:
            self.phase = CheckPhase.FAILED
            self.error = reason

    def step(
        self,
        board_time: float,
        rotor_raw: float,
        hypo_raw: float,
        applied_duty: float | None = None,
    ) -> float:
        """Advance with one sample (board time [s], raw angles [rad]); the duty to command."""
        s = self.settings
        if self._start is None:
            self._start = self._phase_start = board_time
        if self.finished:
            return 0.0
        if board_time - self._start > s.timeout:
            self.fail(f'timeout: not finished within {s.timeout:g} s (phase {self.phase.value})')
            return 0.0
        elapsed = board_time - self._phase_start
        if self.phase is CheckPhase.REST:
            self._rest.append((rotor_raw, hypo_raw))
            if elapsed < s.rest_time:
                return 0.0
            n = len(self._rest)
            self._origin = (
                sum(r for r, _ in self._rest) / n,
                sum(h for _, h in self._rest) / n,
            )
            self._enter(CheckPhase.PULSE, board_time)
            return s.duty
        rotor = rotor_raw - self._origin[0]
        spring = hypo_raw - self._origin[1]
        if self.phase is CheckPhase.PULSE:
            if abs(rotor) > abs(self._rotor_peak):
                self._rotor_peak = rotor
            if abs(spring) > abs(self._spring_peak):
                self._spring_peak = spring
            if abs(rotor) < s.travel and elapsed < s.pulse_time:
                return s.duty
            self._pulse_length = elapsed
            self._enter(CheckPhase.RETURN, board_time)
            return -s.duty
        if elapsed < self._pulse_length:  # RETURN
            return -s.duty
        self.result = self._report()
        self.phase = CheckPhase.DONE
        return 0.0

    def _enter(self, phase: CheckPhase, board_time: float) -> None:
        self.phase = phase
        self._phase_start = board_time

    def _report(self) -> DirectionReport:
        s = self.settings
        counts_moved = self._rotor_peak * self.rotor_direction  # + when the counts went up
        notes = []
        rotor_ok: bool | None = None
        hypo_ok: bool | None = None
        if abs(counts_moved) < s.min_rotor:
            notes.append(
                f'rotor moved {abs(counts_moved):.3f} rad under duty {s.duty:g} (needs '
                f'{s.min_rotor:g}): motor unpowered, blocked, or the duty too small'
            )
        else:
            rotor_ok = counts_moved > 0.0
            notes.append(
                'rotor encoder counts with the motor'
                if rotor_ok
                else 'rotor encoder counts AGAINST the motor (a positive duty turned it '
                f'{counts_moved:+.3f} rad): swap two motor phases or the encoder A/B lines'
            )
            if not rotor_ok:
                notes.append('hypo_direction not checked: the rotor encoder comes first')
            elif abs(self._spring_peak) < s.min_deflection:
                notes.append(
                    f'spring deflected {abs(self._spring_peak) * 1e3:.2f} mrad (needs '
                    f'{s.min_deflection * 1e3:g}): hypo_direction not checked (is the joint '
                    'free to move?)'
                )
            else:
                hypo_ok = (self._spring_peak > 0.0) == (self._rotor_peak > 0.0)
                notes.append(
                    'spring winds with the rotor: hypo_direction right'
                    if hypo_ok
                    else f'spring deflected {self._spring_peak:+.4f} rad while the rotor '
                    f'turned {self._rotor_peak:+.3f} rad: hypo_direction is wrong, flip it'
                )
        return DirectionReport(
            rotor_ok, hypo_ok, counts_moved, self._spring_peak, '; '.join(notes)
        )
