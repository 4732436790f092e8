"""Pushes on the torso CoM, scheduled in simulated time: impulses and held forces."""

from __future__ import annotations

import math
from typing import NamedTuple

from jimi_sim.errors import SimInputError

FORCE_LIMIT = 1e4  # |force| [N] or |impulse| [N s] a push may have
DURATION_LIMIT = 60.0  # [s]
DELAY_LIMIT = 3600.0  # [s]
_EARLY = 1e-12  # [s]: a push due this close to a step's end acts in that step
_NO_IMPULSES: list[tuple[float, float]] = []  # returned, never changed
_NO_FORCE = (0.0, 0.0)


class Push(NamedTuple):
    """A scheduled push: impulse (duration 0) [N s] or force [N] from `start` [s]."""

    fx: float
    fz: float
    duration: float
    start: float


class PushSchedule:
    """Pending pushes; `due` hands each step the impulses and the force it holds (ZOH)."""

    def __init__(self) -> None:
        self._pending: list[Push] = []

    def clear(self) -> None:
        """Drop every pending push."""
        self._pending = []

    def add(
        self, force_x: float, force_z: float, duration: float, delay: float, now: float
    ) -> None:
        """Schedule a push `delay` [s] after `now` [s] (SimInputError: a value out of range)."""
        for name, val in (('force_x', force_x), ('force_z', force_z)):
            if not math.isfinite(val) or abs(val) > FORCE_LIMIT:
                raise SimInputError(f'push {name} = {val}: allowed [-1e4, 1e4]')
        if not (math.isfinite(duration) and 0.0 <= duration <= DURATION_LIMIT):
            raise SimInputError(f'push duration = {duration}: allowed [0, 60] s')
        if not (math.isfinite(delay) and 0.0 <= delay <= DELAY_LIMIT):
            raise SimInputError(f'push start_delay = {delay}: allowed [0, 3600] s')
        self._pending.append(Push(force_x, force_z, duration, now + delay))

    def due(self, t: float, dt: float) -> tuple[list[tuple[float, float]], tuple[float, float]]:
        """The impulses [N s] due in the step [t, t + dt) and the summed force held over it [N].

        Impulses are consumed; forces stay pending until their duration has passed.
        """
        if not self._pending:  # the common case, every step
            return _NO_IMPULSES, _NO_FORCE
        impulses: list[tuple[float, float]] = []
        fx = fz = 0.0
        keep = []
        for p in self._pending:
            started = p.start < t + dt - _EARLY
            if p.duration == 0.0:
                if started:
                    impulses.append((p.fx, p.fz))
                    continue
            elif started:
                if t < p.start + p.duration:
                    fx += p.fx
                    fz += p.fz
                else:
                    continue
            keep.append(p)
        self._pending = keep
        return impulses, (fx, fz)
