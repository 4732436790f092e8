"""Slip episodes of the foot, read from the event list (with `SimConfig.friction_slip`).

With sliding simulated the stance force never leaves the friction cone: where sticking would
need more friction than mu F_z the foot slides instead (SLIP_START), until it sticks again
(SLIP_STOP), lifts off or lands again. An episode is what a cone violation costs on the
ground: how long the foot slid, how far, and how loaded it was when it started.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

from jimi_sim.physics.types import ContactEvent, EventKind

_ENDS = (EventKind.SLIP_STOP, EventKind.LIFTOFF, EventKind.TOUCHDOWN)


@dataclass(frozen=True)
class SlipEpisode:
    """One slide of the foot, from SLIP_START to the event that ended it."""

    start: float  # [s] sim time
    duration: float  # [s]
    distance: float  # |foot x travel| [m]
    normal_force: float  # F_z when it started [N]; 0 for a slide begun by an impact
    ended_by: str  # 'stick' (SLIP_STOP), 'liftoff', 'touchdown' or 'open' (still sliding)


def slip_episodes(events: Iterable[ContactEvent]) -> list[SlipEpisode]:
    """The slip episodes in `events` (time order), each paired with the event that ends it."""
    episodes: list[SlipEpisode] = []
    start: ContactEvent | None = None
    for event in events:
        if event.kind == EventKind.SLIP_START and start is None:
            start = event
        elif start is not None and event.kind in _ENDS:
            episodes.append(_episode(start, event))
            start = None
    if start is not None:
        episodes.append(_episode(start, None))
    return episodes


def _episode(start: ContactEvent, end: ContactEvent | None) -> SlipEpisode:
    ended_by = {
        None: 'open',
        EventKind.SLIP_STOP: 'stick',
        EventKind.LIFTOFF: 'liftoff',
        EventKind.TOUCHDOWN: 'touchdown',
    }[None if end is None else end.kind]
    # A slide begun by an impact carries no stance force (its event holds no impulse).
    normal = start.impulse_z if start.detail != 'impact' else 0.0
    if end is None:
        return SlipEpisode(start.t, 0.0, 0.0, normal, ended_by)
    return SlipEpisode(start.t, end.t - start.t, abs(end.foot_x - start.foot_x), normal, ended_by)
