"""Hop phase machine: touch-down / lift-off with debounce, dwell time and hysteresis."""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

from jimi_common.contact import Contact


class Phase(IntEnum):
    """Hop phase (values match jimi_msgs/ControllerStatus PHASE_*)."""

    FLIGHT = 0
    STANCE = 1


@dataclass(frozen=True)
class ContactEvidence:
    """One sample of what the state says about the foot."""

    reported: int  # RobotState.contact: a Contact value
    grf_z: float  # estimated vertical GRF on the foot [N] (NaN if unknown)
    foot_z: float  # foot height [m]
    foot_z_rate: float  # [m/s]


def foot_loaded(ev: ContactEvidence, force_threshold: float, height_threshold: float) -> bool:
    """Whether this sample says the foot is on the ground.

    A definite contact report wins; without one the foot counts as loaded when the estimated
    vertical GRF exceeds the threshold, or (no force estimate) when it is at the ground and
    not rising.
    """
    if ev.reported == Contact.STANCE:
        return True
    if ev.reported == Contact.FLIGHT:
        return False
    if ev.grf_z == ev.grf_z:  # not NaN
        return ev.grf_z > force_threshold
    return ev.foot_z < height_threshold and ev.foot_z_rate <= 0.05


class PhaseMachine:
    """Flight <-> stance transitions, robust to chatter.

    A transition needs `n` consecutive samples of evidence (debounce) AND a minimum dwell time
    in the current phase, so a bouncing contact signal cannot toggle the phase every sample.
    The controller may also request lift-off (its vertical GRF target reached zero): that
    still respects the dwell time.
    """

    def __init__(self, touchdown_samples: int, liftoff_samples: int, min_phase_time: float):
        """Debounce counts [samples] and the minimum dwell [s]."""
        self.touchdown_samples = max(1, int(touchdown_samples))
        self.liftoff_samples = max(1, int(liftoff_samples))
        self.min_phase_time = float(min_phase_time)
        self.phase = Phase.FLIGHT
        self.t_enter = float('-inf')
        self._on = 0
        self._off = 0
        self.transitions = 0

    def reset(self, phase: Phase, t: float) -> None:
        """Force a phase (e.g. on arming while standing)."""
        self.phase = phase
        self.t_enter = t
        self._on = self._off = 0

    def update(self, t: float, loaded: bool, liftoff_request: bool = False) -> str | None:
        """Feed one sample at time t [s]; returns 'touchdown', 'liftoff' or None."""
        self._on = self._on + 1 if loaded else 0
        self._off = 0 if loaded else self._off + 1
        dwell = t - self.t_enter >= self.min_phase_time
        if self.phase == Phase.FLIGHT:
            if dwell and self._on >= self.touchdown_samples:
                self.reset(Phase.STANCE, t)
                self.transitions += 1
                return 'touchdown'
        elif dwell and (self._off >= self.liftoff_samples or liftoff_request):
            self.reset(Phase.FLIGHT, t)
            self.transitions += 1
            return 'liftoff'
        return None
