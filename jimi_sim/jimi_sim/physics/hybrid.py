"""The hybrid automaton of the foot contact (thesis 3.4.6-3.4.7, 3.5).

`HybridAutomaton.advance` takes one simulator step: RK4 in the current mode, and where the
mode's guard crosses zero, the event located by Brent's method on the step length to
`event_time_tolerance`, the transition applied (touch-down: the inelastic impact map 3.43,
or its sliding variant outside the cone; lift-off; slip start and stop; soft-ground unload and
reload), and the rest of the step integrated in the new mode. An event storm within one step
(grazing, stick-slip chatter at the cone edge) finishes the step without event detection and
is reported as a ZENO event. Every event is appended to the shared event list.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq

from jimi_sim.errors import SimStateError
from jimi_sim.physics.config import SimConfig
from jimi_sim.physics.contact import foot_jacobian, impact_map, sliding_impact_map
from jimi_sim.physics.layout import IQ, IV
from jimi_sim.physics.plant import PlantDynamics
from jimi_sim.physics.types import ContactEvent, ContactMode, EventKind, FloatArray

LIFT_MARGIN_FRACTION = 0.05  # of the weight: exact lift-off guard below (see guard)
HINT_CONE_RATIO = 0.8  # |F_x| / (mu F_z) above which the cone is checked exactly
CONE_TOLERANCE = 1.0e-6  # relative: a stick force this close to the cone edge still sticks
SLIP_STOP_VELOCITY = 1.0e-9  # [m/s] sliding stops once the foot moves back faster than this
SOFT_CLEARANCE = 1.0e-3  # [m] soft contact ends when the foot is this far above its anchor
_FLIGHT, _STICK, _SLIP, _SOFT, _SOFT_FREE = (
    ContactMode.FLIGHT,
    ContactMode.STICK,
    ContactMode.SLIP,
    ContactMode.SOFT,
    ContactMode.SOFT_FREE,
)


class HybridAutomaton:
    """Guards, event location and transitions of the contact modes, over a PlantDynamics."""

    def __init__(
        self, plant: PlantDynamics, config: SimConfig, events: list[ContactEvent]
    ) -> None:
        self.plant = plant
        self.config = config
        self.events = events
        # Below this vertical GRF [N] the lift-off guard is evaluated exactly at the step end;
        # above it the GRF of RK4's last stage (O(h^2) away) cannot be near zero.
        self.lift_margin = LIFT_MARGIN_FRACTION * plant.mass * plant.g
        # (state, lambda_x, lambda_z, from the hint) of the last stance guard evaluation
        self.glam: tuple[FloatArray | None, float, float, bool] = (None, 0.0, 0.0, False)
        self.mode_before = _FLIGHT
        self._integrate = plant.integrate  # bound once: the step loop's hot call
        self.reset()

    def reset(self) -> None:
        """Forget the losses and the lift-off bookkeeping (the event list is the caller's)."""
        self.impact_loss = 0.0  # kinetic energy lost in impacts since reset [J]
        self.impulse_work = 0.0  # work of impulsive pushes since reset [J]
        self.just_left = False
        # <= 0: the (Baumgarte-sized, ~1e-9 m) penetration the foot left the ground with, so
        # that leaving does not immediately count as a new touch-down [m]
        self.lift_offset = 0.0
        self.zeno_steps = 0  # steps cut short by an event storm (reported as ZENO events)

    # ------------------------------------------------------------------ one step
    def advance(
        self, x: FloatArray, mode: ContactMode, t0: float, dt: float
    ) -> tuple[FloatArray, ContactMode]:
        """The state and mode dt [s] after (x, mode) at time t0 [s], events located."""
        remaining = dt
        events = 0
        while True:
            x1 = self._integrate(x, remaining, mode)
            g1, kind = self.guard(x1, mode)
            if g1 > 0.0 or (mode == _FLIGHT and g1 > -1e-13 and self.just_left):
                x = x1
                break
            s = self._locate(x, remaining, mode)
            x = self._integrate(x, s, mode) if s > 0.0 else x.copy()
            kind = self.guard(x, mode)[1]
            t_event = t0 + (dt - remaining) + s
            self.mode_before = mode
            mode = self._transition(x, kind, t_event)
            self.just_left = mode == _FLIGHT
            remaining -= s
            events += 1
            if remaining <= 0.0:
                break
            if events >= self.config.max_events_per_step:
                # Zeno / grazing chatter (e.g. stick-slip at the cone edge, a touch-down with
                # zero normal velocity): finish this step in the current mode without event
                # detection, report it, and let the next step resolve the contact afresh.
                x = self._integrate(x, remaining, mode)
                self.zeno_steps += 1
                xf, zf, *_ = self.plant.foot(x)
                self.events.append(
                    ContactEvent(
                        EventKind.ZENO,
                        t0 + dt,
                        xf,
                        zf,
                        detail=f'{events} events, last {kind.name}',
                    )
                )
                break
        self.just_left = False
        return x, mode

    # ------------------------------------------------------------------ guards / events
    def guard(self, x: FloatArray, mode: ContactMode) -> tuple[float, EventKind]:
        """The mode's guard (continuous, positive while the mode holds) and its event kind.

        Several conditions combine as their minimum; the kind is the one that is smallest.
        """
        p = self.plant
        if mode == _FLIGHT:
            xf, zf, *_ = p.foot(x)
            return zf - self.config.terrain.height(xf) - self.lift_offset, EventKind.TOUCHDOWN
        if mode == _SOFT:  # loaded until the spring-damper force (3.31) reaches zero
            _, zf, ss, cs, st, ct = p.foot(x)
            p.fill_jacobian(ss, cs, st, ct)
            vfz = float(p.J[1] @ x[IV])
            return p.kgp * (p.anchor[1] - zf) - p.kgd * vfz, EventKind.SOFT_UNLOAD
        if mode == _SOFT_FREE:
            # unloaded: reload if the force turns positive, leave once the foot is clear of
            # the anchor by SOFT_CLEARANCE (no chatter at grazing)
            _, zf, ss, cs, st, ct = p.foot(x)
            p.fill_jacobian(ss, cs, st, ct)
            vfz = float(p.J[1] @ x[IV])
            reload = -(p.kgp * (p.anchor[1] - zf) - p.kgd * vfz)
            clear = p.anchor[1] + SOFT_CLEARANCE - zf
            if reload < clear:
                return reload, EventKind.SOFT_RELOAD
            return clear, EventKind.LIFTOFF
        hint, lx, lz = p.hint
        approx = (
            hint is x
            and lz > self.lift_margin
            and (not self.config.friction_slip or abs(lx) < HINT_CONE_RATIO * p.mu * lz)
        )
        if not approx:  # near a guard: the exact force at x
            _, lx, lz = p.deriv(x, mode)
        self.glam = (x, lx, lz, approx)
        value, kind = lz, EventKind.LIFTOFF
        if mode == _STICK:
            if self.config.friction_slip:
                margin = p.mu * lz - abs(lx)
                if margin < value:
                    value, kind = margin, EventKind.SLIP_START
            return value, kind
        # SLIP: the foot keeps sliding in the slip direction
        _, _, ss, cs, st, ct = p.foot(x)
        p.fill_jacobian(ss, cs, st, ct)
        along = p.slip_dir * float(p.J[0] @ x[IV]) + SLIP_STOP_VELOCITY
        if along < value:
            value, kind = along, EventKind.SLIP_STOP
        return value, kind

    def _locate(self, x0: FloatArray, h: float, mode: ContactMode) -> float:
        """Step length s in [0, h] at which the mode's guard crosses zero (Brent)."""
        g0 = self.guard(x0, mode)[0]
        if g0 <= 0.0:
            return 0.0

        def g(s: float) -> float:
            return self.guard(self._integrate(x0, s, mode), mode)[0]

        tol = self.config.event_time_tolerance
        return float(brentq(g, 0.0, h, xtol=tol, rtol=4.0 * np.finfo(float).eps, maxiter=200))

    # ------------------------------------------------------------------ transitions
    def _impact(self, x: FloatArray, t: float, kind: EventKind) -> ContactMode:
        """Inelastic impact map (3.43) at a touch-down; return the stance mode it leads to."""
        p = self.plant
        q, v = x[IQ], x[IV]
        xf, zf, *_ = p.foot(q)
        J = foot_jacobian(q, p.ls, p.lt)
        v_new, lam = impact_map(p.model, p.data, q, v, J)
        Jv = J @ v
        ke0 = p.kinetic(q, v)
        ratio = abs(lam[0]) / (p.mu * lam[1]) if lam[1] > 0.0 else math.inf
        mode = _STICK
        if ratio > 1.0:
            impulse = (float(lam[0]), float(lam[1]))
            why = 'impact impulse outside the friction cone'
            self.events.append(ContactEvent.friction_violation(t, (xf, zf), impulse, ratio, why))
            if self.config.friction_slip:
                p.slip_dir = 1.0 if Jv[0] > 0.0 else -1.0
                v_new, lam = sliding_impact_map(p.model, p.data, q, v, J, p.mu, p.slip_dir)
                mode = _SLIP
                if p.slip_dir * float(J[0] @ v_new) <= 0.0:  # stopped within the impact
                    v_new, lam = impact_map(p.model, p.data, q, v, J)
                    mode = _STICK
        x[IV] = v_new
        loss = ke0 - p.kinetic(q, v_new)
        self.impact_loss += loss
        p.anchor = (xf, zf)
        self.events.append(
            ContactEvent(kind, t, xf, zf, float(lam[0]), float(lam[1]), loss, ratio)
        )
        if mode == _SLIP:
            p.slip_mu = p.mu
            self.events.append(ContactEvent(EventKind.SLIP_START, t, xf, zf, detail='impact'))
            return mode
        return self._resolve_contact(x, t)

    def _resolve_contact(self, x: FloatArray, t: float, leaving: str = '') -> ContactMode:
        """The consistent contact mode for a foot on the ground with zero normal velocity.

        Stick if its normal force pushes (and, with friction_slip, lies in the cone); flight
        if the free foot would not accelerate into the ground; otherwise the stick solution
        would have to pull the ground and the foot must slide: slip with mu, or frictionless
        if even that cannot push (reported as a FRICTION_VIOLATION 'forced slip').
        """
        p = self.plant
        xf, zf, ss, cs, st, ct = p.foot(x)
        _, lx, lz = p.deriv(x, _STICK)
        if leaving == 'liftoff':
            lz = min(lz, 0.0)
        elif (
            leaving != 'slip'
            and lz > 0.0
            and (not self.config.friction_slip or abs(lx) <= p.mu * lz * (1.0 + CONE_TOLERANCE))
        ):
            return _STICK
        v = x[IV]
        if lz <= 0.0:
            xd = p.deriv(x, _FLIGHT)[0]
            p.fill_jacobian(ss, cs, st, ct)
            wt = v[2] + v[3]
            ws = wt + v[4]
            jdz = p.ls * cs * ws * ws + p.lt * ct * wt * wt
            az_free = float(p.J[1] @ xd[IV]) + jdz
            if az_free >= 0.0 or float(p.J[1] @ v) > 0.0:
                self.events.append(ContactEvent(EventKind.LIFTOFF, t, xf, zf))
                self.lift_offset = min(0.0, zf - self.config.terrain.height(xf))
                return _FLIGHT
        p.slip_dir = -1.0 if lx > 0.0 else 1.0
        p.slip_mu = p.mu
        _, _, lz_slip = p.deriv(x, _SLIP)
        forced = lz <= 0.0
        if lz_slip <= 0.0:
            p.slip_mu = 0.0
        ratio = abs(lx) / (p.mu * lz) if lz > 0.0 else math.inf
        if forced:
            why = 'forced slip: sticking would pull the ground' + (
                ' (frictionless)' if p.slip_mu == 0.0 else ''
            )
            self.events.append(ContactEvent.friction_violation(t, (xf, zf), (lx, lz), ratio, why))
        self.events.append(ContactEvent(EventKind.SLIP_START, t, xf, zf, lx, lz, 0.0, ratio))
        return _SLIP

    def _transition(self, x: FloatArray, kind: EventKind, t: float) -> ContactMode:
        """Apply the event `kind` at state x (modified in place); return the new mode."""
        p = self.plant
        xf, zf, *_ = p.foot(x)
        if kind == EventKind.TOUCHDOWN:
            self.lift_offset = 0.0
            h = self.config.terrain.height(xf)
            if abs(zf - h) > 1e-6:  # the guard jumped: the foot hit the side of a box
                self.events.append(
                    ContactEvent(EventKind.WALL_COLLISION, t, xf, zf, detail='foot caught')
                )
            if self.config.contact == 'soft':
                p.anchor = (xf, zf)
                self.events.append(ContactEvent(EventKind.TOUCHDOWN, t, xf, zf))
                return _SOFT
            return self._impact(x, t, EventKind.TOUCHDOWN)
        if kind == EventKind.SOFT_UNLOAD:
            p.anchor = (xf, p.anchor[1])  # the tangential spring lets go
            return _SOFT_FREE
        if kind == EventKind.SOFT_RELOAD:
            p.anchor = (xf, p.anchor[1])
            return _SOFT
        if kind == EventKind.LIFTOFF:
            if self.mode_before == _SOFT_FREE:
                self.events.append(ContactEvent(EventKind.LIFTOFF, t, xf, zf))
                self.lift_offset = min(0.0, zf - self.config.terrain.height(xf))
                return _FLIGHT
            return self._resolve_contact(x, t, 'liftoff')
        if kind == EventKind.SLIP_START:
            return self._resolve_contact(x, t, 'slip')
        if kind == EventKind.SLIP_STOP:
            # the tangential foot velocity crossed zero: stick where it is now, if consistent
            p.anchor = (xf, p.anchor[1])
            self.events.append(ContactEvent(EventKind.SLIP_STOP, t, xf, zf))
            return self._resolve_contact(x, t)
        raise SimStateError(f'no transition for event {kind!r}')

    # ------------------------------------------------------------------ impulses
    def apply_impulse(
        self, x: FloatArray, mode: ContactMode, t: float, px: float, pz: float
    ) -> ContactMode:
        """Impulse [N s] on the torso CoM (x changed in place); in stance the foot reacts.

        Returns the mode after it: stick if the foot constraint can push, else flight.
        """
        p = self.plant
        q, v = x[IQ], x[IV]
        sb, cb = math.sin(q[2]), math.cos(q[2])
        gen = np.array([px, pz, -p.ab * (cb * px + sb * pz), 0.0, 0.0])
        Minv, MJt, xf, zf = p.minv_j(q)
        ke0 = p.kinetic(q, v)
        v1 = v + Minv @ gen
        ke1 = p.kinetic(q, v1)
        self.impulse_work += ke1 - ke0
        if mode in (_STICK, _SLIP):
            lam = -np.linalg.solve(p.J @ MJt, p.J @ v1)
            if lam[1] > 0.0:
                v2 = v1 + MJt @ lam
                self.impact_loss += ke1 - p.kinetic(q, v2)
                v1 = v2
                mode = _STICK
            else:
                mode = _FLIGHT
                self.events.append(ContactEvent(EventKind.LIFTOFF, t, xf, zf, 0, 0))
        x[IV] = v1
        self.events.append(ContactEvent(EventKind.PUSH, t, xf, zf, px, pz, detail='impulse'))
        return mode
