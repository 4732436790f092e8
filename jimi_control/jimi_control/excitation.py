"""Joint excitation for identification on the robot hung in its harness (thesis ch. 8).

A multisine joint torque per joint (Schroeder phases: a low crest factor; the hip and the knee
on interleaved frequency grids, so that each joint's response to each tone is told apart),
faded in and out, scaled to reach `amplitude` [N m] and never exceed it. Before it leaves, each
torque passes the safety guard, per joint and per sample:

- outside the joint range shrunk by `joint_margin`, the torque is at most (towards the range)
  a spring-damper pulling the joint back in (`range_stiffness`, `range_damping`);
- above `max_velocity`, a torque that accelerates the joint further is cut;
- at a spring deflection above `max_deflection` (the HypoSEA's usable range), it is cut;
- without a joint sample for `state_timeout`, or after an e-stop, everything is zero (the
  e-stop also ends the excitation).

Every cut is counted by reason (`cuts`). The torques go to the torque loops
(JointTorqueCommand), which turn them into motor voltages like in hopping; the guard acts on
the command, so a joint's momentum and the torque loop's lag carry it past: measured on the
hung simulated HypoSEAs at 20 N m, up to 0.1 rad past the range and 4 rad/s over the speed
limit (jimi_sim/test/test_sim_harness.py). Keep the range well inside the swept stops.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
import math

import numpy as np

from jimi_control.errors import ControlError

JOINTS = ('hip', 'knee')
PERIOD = 20.0  # [s] the multisine's period: its tones are multiples of 1 / PERIOD


@dataclass(frozen=True)
class ExcitationSettings:
    """The signal and its guard (units beside each field)."""

    duration: float = 30.0  # [s] of excitation, fades included
    amplitude: tuple[float, float] = (20.0, 20.0)  # peak |torque| of hip, knee [N m]
    f_min: float = 0.5  # lowest tone [Hz]
    f_max: float = 6.0  # highest tone [Hz]
    tones: int = 12  # per joint
    fade: float = 2.0  # fade in and out [s]
    joint_min: tuple[float, float] = (-1.0, -0.2)  # hip, knee range [rad] (boards.yaml's)
    joint_max: tuple[float, float] = (1.0, 2.2)
    joint_margin: float = 0.2  # [rad] inside the range: no torque pushing further out
    range_stiffness: float = 60.0  # beyond it, pulled back in [N m/rad] ...
    range_damping: float = 6.0  # ... and damped [N m s/rad]
    max_velocity: float = 6.0  # [rad/s]
    max_deflection: float = 1.5  # |theta_e| [rad]
    state_timeout: float = 0.05  # [s] without a joint sample: zero torque

    def __post_init__(self) -> None:
        """Refuse settings out of range, naming the value and the range."""
        checks = {
            'duration': (self.duration, 1.0, 3600.0),
            'f_min': (self.f_min, 0.01, 50.0),
            'f_max': (self.f_max, self.f_min, 100.0),
            'tones': (self.tones, 1, 100),
            'fade': (self.fade, 0.0, self.duration / 2.0),
            'joint_margin': (self.joint_margin, 0.0, 1.0),
            'range_stiffness': (self.range_stiffness, 0.0, 1e4),
            'range_damping': (self.range_damping, 0.0, 1e3),
            'max_velocity': (self.max_velocity, 0.1, 50.0),
            'max_deflection': (self.max_deflection, 0.01, 3.0),
            'state_timeout': (self.state_timeout, 1e-3, 1.0),
        }
        for k, a in enumerate(self.amplitude):
            checks[f'amplitude[{JOINTS[k]}]'] = (a, 0.0, 200.0)
        for name, (value, low, high) in checks.items():
            if not low <= value <= high:
                raise ControlError(
                    f'excitation {name} = {value} is out of range: allowed [{low:g}, {high:g}]'
                )
        for k, joint in enumerate(JOINTS):
            lo = self.joint_min[k] + self.joint_margin
            hi = self.joint_max[k] - self.joint_margin
            if not lo < hi:
                raise ControlError(
                    f'excitation {joint}: joint range [{self.joint_min[k]}, '
                    f'{self.joint_max[k]}] rad leaves nothing inside the margin '
                    f'{self.joint_margin} rad'
                )


@dataclass(frozen=True)
class JointSample:
    """What the guard needs of one joint now."""

    angle: float  # [rad]
    velocity: float  # [rad/s]
    deflection: float  # spring theta_e [rad] (nan: not known, not guarded)


class Excitation:
    """The multisine and its guard; call `torques` at the command rate."""

    def __init__(self, settings: ExcitationSettings | None = None) -> None:
        """Build the tone tables of both joints."""
        self.settings = s = settings or ExcitationSettings()
        # tones on multiples of 1 / PERIOD: the multisine repeats every PERIOD s exactly
        grid = np.unique(np.round(np.linspace(s.f_min, s.f_max, 2 * s.tones) * PERIOD))
        if grid.size < 2 * s.tones or grid[0] < 1:
            raise ControlError(
                f'excitation: {2 * s.tones} tones between f_min {s.f_min} and f_max {s.f_max} '
                f'Hz do not fit a {1.0 / PERIOD:g} Hz grid: widen the band or use fewer tones'
            )
        grid = grid / PERIOD
        self.frequencies = (grid[0::2], grid[1::2])  # hip, knee: interleaved [Hz]
        k = np.arange(1, s.tones + 1)
        self.phases = -math.pi * k * (k - 1) / s.tones  # Schroeder
        # each sum scaled to its peak over one period: the torque reaches the amplitude
        window = np.arange(0.0, PERIOD, 1e-3)[:, None]
        self._scale = []
        for j in range(2):
            sums = np.sin(2.0 * math.pi * self.frequencies[j] * window + self.phases).sum(axis=1)
            self._scale.append(1.0 / max(float(np.max(np.abs(sums))), 1e-9))
        self.cuts: Counter[str] = Counter()
        self.start: float | None = None
        self.stopped = ''  # why it ended early ('' = it did not)

    def signal(self, t: float) -> tuple[float, float]:
        """The unguarded torques [N m] at t [s] after the start: |tau| <= amplitude."""
        s = self.settings
        if not 0.0 <= t <= s.duration:
            return 0.0, 0.0
        fade = 1.0
        if s.fade > 0.0:
            fade = min(1.0, t / s.fade, (s.duration - t) / s.fade)
        out = []
        for j in range(2):
            tones = np.sin(2.0 * math.pi * self.frequencies[j] * t + self.phases)
            unit = max(-1.0, min(1.0, float(tones.sum()) * self._scale[j]))
            out.append(s.amplitude[j] * fade * unit)
        return out[0], out[1]

    def finished(self, now: float) -> bool:
        """The excitation is over (its duration, or an e-stop)."""
        return bool(self.stopped) or (
            self.start is not None and now - self.start > self.settings.duration
        )

    def estop(self) -> None:
        """Stop for good: every later torque is zero."""
        self.stopped = self.stopped or 'e-stop'

    def torques(
        self, now: float, joints: tuple[JointSample, JointSample] | None, sample_time: float
    ) -> tuple[float, float]:
        """The guarded torques [N m] at `now` [s].

        joints: the latest samples of hip and knee, taken at `sample_time` [s] (None: none yet).
        """
        s = self.settings
        if self.stopped:
            return 0.0, 0.0
        if joints is None or now - sample_time > s.state_timeout:
            self.cuts['no joint state'] += 1
            return 0.0, 0.0
        if self.start is None:
            self.start = now
        raw = self.signal(now - self.start)
        out = []
        for k, (tau, joint) in enumerate(zip(raw, joints, strict=True)):
            out.append(self._guard(k, tau, joint))
        return out[0], out[1]

    def _guard(self, k: int, tau: float, j: JointSample) -> float:
        s, name = self.settings, JOINTS[k]
        if not (math.isfinite(j.angle) and math.isfinite(j.velocity)):
            self.cuts[f'{name}: non-finite state'] += 1
            return 0.0
        lo, hi = s.joint_min[k] + s.joint_margin, s.joint_max[k] - s.joint_margin
        if j.angle > hi or j.angle < lo:  # outside: a spring-damper back into the range
            edge = hi if j.angle > hi else lo
            back = -s.range_stiffness * (j.angle - edge) - s.range_damping * j.velocity
            limit = s.amplitude[k]
            back = max(-limit, min(limit, back))
            if (j.angle > hi and tau > back) or (j.angle < lo and tau < back):
                self.cuts[f'{name}: joint range'] += 1
                tau = back
        if abs(j.velocity) > s.max_velocity and tau * j.velocity > 0.0:
            self.cuts[f'{name}: velocity'] += 1
            tau = 0.0
        if math.isfinite(j.deflection) and abs(j.deflection) > s.max_deflection:
            self.cuts[f'{name}: deflection'] += 1
            return 0.0
        return tau
