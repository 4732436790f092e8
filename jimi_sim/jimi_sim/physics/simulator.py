"""The hybrid rigid-body + HypoSEA simulator of JIMI (thesis 3.4-3.6, 4.2-4.6).

State vector x (one flat float array, integrated with fixed-step RK4):
    x[0:5]   q = [x_hip, z_hip, theta_body, hip, knee]       [m, m, rad, rad, rad]
    x[5:10]  v = dq/dt                                      [m/s, rad/s]
    x[10:13] hip HypoSEA:  i_m [A], theta_r [rad], thetadot_r [rad/s]
    x[13:16] knee HypoSEA: i_m [A], theta_r [rad], thetadot_r [rad/s]
    x[16]    bus voltage [V]
    x[17:21] energy accumulators [J]: work in, dissipated, contact work, external work
The accumulators are integrated by the same RK4 as the state, so the energy balance
(`Energies.balance`) holds to the integrator's truncation error.

Hybrid modes: FLIGHT (Pinocchio ABA), STICK (KKT of 3.34 with Baumgarte drift stabilization:
the GRF are the Lagrange multipliers), SLIP (normal constraint + Coulomb force on the cone
edge), SOFT (3.30-3.31). Transitions are located by Brent's method on the RK4 step length to
`event_time_tolerance`; touch-down applies the impact map (3.43).
"""

from __future__ import annotations

from dataclasses import replace
import math
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from scipy.optimize import brentq
import yaml

from jimi_description.hyposea import rotor_angle as hyposea_rotor_angle
from jimi_description.hyposea import spring_energy
from jimi_description.model import (
    build_model,
    model_to_thesis,
    thesis_to_model,
    thesis_velocity_map,
)
from jimi_description.params import ACTUATOR_NAMES, RobotParams
from jimi_sim.errors import SimConfigError, SimInputError, SimStateError
from jimi_sim.physics.config import CONFIG_DIR, SimConfig
from jimi_sim.physics.contact import foot_jacobian, impact_map, sliding_impact_map
from jimi_sim.physics.types import (
    ActuatorTruth,
    ContactEvent,
    ContactMode,
    Energies,
    EventKind,
    FloatArray,
    Powers,
    RobotStateData,
    SimState,
)

NX = 21
LIFT_MARGIN_FRACTION = 0.05  # of the weight: exact lift-off guard below (see _guard)
HINT_CONE_RATIO = 0.8  # |F_x| / (mu F_z) above which the cone is checked exactly
CONE_TOLERANCE = 1.0e-6  # relative: a stick force this close to the cone edge still sticks
SLIP_STOP_VELOCITY = 1.0e-9  # [m/s] sliding stops once the foot moves back faster than this
SOFT_CLEARANCE = 1.0e-3  # [m] soft contact ends when the foot is this far above its anchor
IQ, IV = slice(0, 5), slice(5, 10)
IACT = (10, 13)  # first index of each actuator block (hip, knee)
IBUS = 16
IW_IN, IW_DISS, IW_CONTACT, IW_EXT = 17, 18, 19, 20
_FLIGHT, _STICK, _SLIP, _SOFT, _SOFT_FREE = (
    ContactMode.FLIGHT,
    ContactMode.STICK,
    ContactMode.SLIP,
    ContactMode.SOFT,
    ContactMode.SOFT_FREE,
)


def lcs_w(ls: float, cs: float, ws: float, lt: float, ct: float, wt: float) -> float:
    """Vertical centripetal foot acceleration (Jdot v)_z [m/s^2].

    l_s cos(th_s) w_s^2 + l_t cos(th_t) w_t^2 with link lengths [m], rates [rad/s].
    """
    return ls * cs * ws * ws + lt * ct * wt * wt


def _load_compiled() -> Any:
    """The numba module (imported on demand: the first use compiles or loads its cache)."""
    try:
        from jimi_sim.physics import compiled
    except ImportError as exc:  # numba missing: say how to get on
        raise SimConfigError(
            f"dynamics = 'compiled' needs numba ({exc}); install requirements/runtime.txt "
            "or set dynamics: 'pinocchio'"
        ) from None
    return compiled


class _Push:
    """A scheduled push on the torso CoM: impulse (duration 0) [N s] or force [N]."""

    __slots__ = ('duration', 'fx', 'fz', 'start')

    def __init__(self, fx: float, fz: float, duration: float, start: float) -> None:
        self.fx, self.fz, self.duration, self.start = fx, fz, duration, start


def load_initial_states(path: str | Path = '') -> dict[str, dict[str, Any]]:
    """The named initial states of a YAML file ('' = jimi_sim/config/initial_states.yaml)."""
    file = Path(path) if path else CONFIG_DIR / 'initial_states.yaml'
    if not path and not file.exists():
        try:
            from ament_index_python.packages import get_package_share_directory

            file = Path(get_package_share_directory('jimi_sim')) / 'config' / file.name
        except (ImportError, LookupError):
            pass
    try:
        raw = yaml.safe_load(file.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise SimConfigError(f'initial_states_file = {str(file)!r}: {exc}') from None
    if not isinstance(raw, dict):
        raise SimConfigError(f'{file}: expected a mapping of state name -> coordinates')
    return raw


class Simulator:
    """Planar JIMI with rigid/soft ground, ideal or HypoSEA actuators, pushes and terrain.

    Create one per simulation; `reset()` then `step(u)` at `config.dt`.
    """

    def __init__(self, robot: RobotParams, config: SimConfig | None = None) -> None:
        """Build the model once; refuse inconsistent settings (SimConfigError)."""
        self.config = config if config is not None else SimConfig()
        self.config.validate()
        cfg = self.config
        self.source_robot = robot  # as given (with_config starts from it again)
        if cfg.plane_tilt >= 0.0:  # a backboard tilt of its own, not the description's (7.2)
            robot = replace(robot, plane_tilt=cfg.plane_tilt)
        self.robot = robot  # as simulated (its plane_gravity is the simulated one)
        self._hyposea = cfg.actuators == 'hyposea'
        if self._hyposea:
            missing = [n for n in ACTUATOR_NAMES if n not in robot.actuators]
            if missing:
                raise SimConfigError(
                    f"actuators = 'hyposea' needs actuator parameters for {missing} "
                    f'in robot description {robot.name!r}'
                )
        self.jimi = build_model(robot)
        self._model = self.jimi.model
        self._data = self._model.createData()
        self._ls, self._lt = robot.shank.length, robot.thigh.length
        self._ab = robot.body.a
        self._mass = robot.total_mass
        self._g = robot.plane_gravity
        self._mu = robot.ground.friction
        self._kgp, self._kgd = robot.ground.stiffness, robot.ground.damping
        self._omega_b = 2.0 * math.pi * cfg.baumgarte_frequency
        self._acts = [robot.actuators[n] for n in ACTUATOR_NAMES] if self._hyposea else []
        if robot.actuators:
            self._bj = tuple(
                robot.actuators[n].b_j if cfg.joint_friction and n in robot.actuators else 0.0
                for n in ACTUATOR_NAMES
            )
            self._v_nominal = min(a.supply_voltage for a in robot.actuators.values())
            self._v_max = min(a.max_voltage for a in robot.actuators.values())
        else:
            self._bj = (0.0, 0.0)
            self._v_nominal, self._v_max = 48.0, 48.0
        self._regen = cfg.supply.regeneration
        self._cap = cfg.supply.capacitance
        self._r_bleed = cfg.supply.bleed_resistance
        self._tau = np.zeros(5)
        self._joint_tau = (0.0, 0.0)
        # (state array, input, mode, torques): joint_torques() once per state (boards, sensors)
        self._torque_cache: tuple[Any, ...] = (None, 0.0, 0.0, None, (0.0, 0.0))
        self._duty_input = cfg.hyposea_input == 'duty'
        self._dry_v = cfg.dry_friction_velocity
        # per-actuator constants as plain floats for the hot path
        self._ac = [
            (
                a.G_er,
                a.G_je,
                a.K_e * 2.0 * a.r,
                2.0 * a.r,
                a.l_p,
                a.b_e,
                a.dry_friction,
                a.R_m,
                a.K_T,
                a.L_m,
                a.b_r,
                a.I_r,
            )
            for a in self._acts
        ]
        self._compiled = None
        if cfg.dynamics == 'compiled':
            self._compiled = _load_compiled()
            self._P = self._compiled.parameters(
                robot,
                joint_friction=self._bj,
                actuators=self._ac,
                duty_input=self._duty_input,
                regeneration=self._regen,
                dry_friction_velocity=self._dry_v,
                v_nominal=self._v_nominal,
                bleed_resistance=self._r_bleed,
                capacitance=self._cap,
                baumgarte_omega=self._omega_b,
            )
            self._u_arr = np.zeros(2)
            self._ctx = np.zeros(5)  # push F_x, F_z [N], anchor x, z [m], slip ratio
            self._mats = np.empty((self._compiled.N_MATS, 5, 5))  # scratch of deriv()
            self._vecs = np.empty((self._compiled.N_VECS, 5))
        self._J = np.zeros((2, 5))
        self._J[0, 0] = self._J[1, 1] = 1.0
        self._Jt = self._J.T
        self._u = [0.0, 0.0]
        self._initial_states = load_initial_states(cfg.initial_states_file)
        self._x = np.zeros(NX)
        self._mode = _FLIGHT
        self._anchor = (0.0, 0.0)
        self._slip_dir = 0.0
        self._slip_mu = self._mu  # friction coefficient of the current slip (0: forced)
        self._t = 0.0
        self._steps = 0
        self._events: list[ContactEvent] = []
        self._pushes: list[_Push] = []
        self._impact_loss = 0.0
        self._impulse_work = 0.0
        self._friction_violations = 0
        self._max_friction_ratio = 0.0
        self._in_violation = False
        self._overvoltage = False
        self._lam = (0.0, 0.0)
        self._glam: tuple[FloatArray | None, float, float, bool] = (None, 0.0, 0.0, False)
        self._hint: tuple[FloatArray | None, float, float] = (None, 0.0, 0.0)
        # Below this vertical GRF [N] the lift-off guard is evaluated exactly at the step end;
        # above it the GRF of RK4's last stage (O(h^2) away) cannot be near zero.
        self._lift_margin = LIFT_MARGIN_FRACTION * self._mass * self._g
        self._push_force = (0.0, 0.0)
        self._just_left = False
        self._lift_offset = 0.0
        self.zeno_steps = 0  # steps cut short by an event storm (reported as ZENO events)
        self.fallen = False  # a knee, hip or head went below the terrain (FALL event)
        self._mode_before = _FLIGHT
        self.reset('standing' if 'standing' in self._initial_states else None)

    # ------------------------------------------------------------------ state access
    @property
    def t(self) -> float:
        """Simulated time since reset [s]."""
        return self._t

    @property
    def q(self) -> FloatArray:
        """Model configuration [x_hip, z_hip, theta_body, hip, knee] (a copy)."""
        return self._x[IQ].copy()

    @property
    def v(self) -> FloatArray:
        """Model velocity (a copy)."""
        return self._x[IV].copy()

    @property
    def x(self) -> FloatArray:
        """The full integrated state vector (a copy; layout in the module docstring)."""
        return self._x.copy()

    @property
    def mode(self) -> ContactMode:
        """The current hybrid contact mode."""
        return self._mode

    @property
    def in_contact(self) -> bool:
        """True in stance (stick, slip or loaded soft ground contact)."""
        return self._mode != _FLIGHT and self._mode != _SOFT_FREE

    @property
    def grf(self) -> tuple[float, float]:
        """Ground reaction force on the foot, world [F_x, F_z] [N] at the current state."""
        if not self.in_contact:
            return (0.0, 0.0)
        _, lx, lz = self._deriv(self._x, self._mode)
        return (lx, lz)

    @property
    def events(self) -> tuple[ContactEvent, ...]:
        """Every event since reset, in time order."""
        return tuple(self._events)

    @property
    def event_count(self) -> int:
        """Number of events since reset (use events[n:] to read the new ones)."""
        return len(self._events)

    @property
    def steps(self) -> int:
        """Steps taken since reset."""
        return self._steps

    @property
    def friction_report(self) -> tuple[int, float]:
        """(steps whose stance force was outside the cone, largest |F_x|/(mu F_z) seen)."""
        return self._friction_violations, self._max_friction_ratio

    @property
    def bus_voltage(self) -> float:
        """Motor bus voltage [V]."""
        return float(self._x[IBUS])

    @property
    def initial_state_names(self) -> tuple[str, ...]:
        """Names reset() accepts."""
        return tuple(self._initial_states)

    # ------------------------------------------------------------------ kinematics helpers
    def _foot(self, q: FloatArray) -> tuple[float, float, float, float, float, float]:
        """(x_f, z_f, sin th_s, cos th_s, sin th_t, cos th_t) of configuration q."""
        tt = q[2] + q[3]
        ts = tt + q[4]
        ss, cs, st, ct = math.sin(ts), math.cos(ts), math.sin(tt), math.cos(tt)
        ls, lt = self._ls, self._lt
        return q[0] + ls * ss + lt * st, q[1] - ls * cs - lt * ct, ss, cs, st, ct

    def _fill_jacobian(self, ss: float, cs: float, st: float, ct: float) -> None:
        """Foot Jacobian d(x_f, z_f)/dv into self._J (thesis_velocity_map rows 3-4)."""
        ls, lt = self._ls, self._lt
        J = self._J
        jx_s, jz_s = ls * cs, ls * ss
        J[0, 0], J[0, 1] = 1.0, 0.0
        J[0, 2] = J[0, 3] = jx_s + lt * ct
        J[0, 4] = jx_s
        J[1, 0], J[1, 1] = 0.0, 1.0
        J[1, 2] = J[1, 3] = jz_s + lt * st
        J[1, 4] = jz_s

    def foot_position(self) -> tuple[float, float]:
        """World (x, z) of the point foot [m]."""
        xf, zf, *_ = self._foot(self._x)
        return xf, zf

    def foot_velocity(self) -> tuple[float, float]:
        """World velocity of the foot [m/s]."""
        _, _, ss, cs, st, ct = self._foot(self._x)
        self._fill_jacobian(ss, cs, st, ct)
        fv = self._J @ self._x[IV]
        return float(fv[0]), float(fv[1])

    # ------------------------------------------------------------------ dynamics
    def _all_finite(self, x: FloatArray) -> bool:
        """No NaN or inf in x (compiled: no temporary arrays on the hot path)."""
        if self._compiled is not None:
            return bool(self._compiled.all_finite(x))
        return bool(np.all(np.isfinite(x)))

    def _sync_compiled(self) -> None:
        """Copy the held input, push force, anchor and slip direction for compiled code."""
        self._u_arr[0], self._u_arr[1] = self._u
        c = self._ctx
        c[0], c[1] = self._push_force
        c[2], c[3] = self._anchor
        c[4] = -self._slip_mu * self._slip_dir

    def _deriv(self, x: FloatArray, mode: ContactMode) -> tuple[FloatArray, float, float]:
        """dx/dt in a given mode, and the ground force (lambda_x, lambda_z) [N]."""
        if self._compiled is None:
            return self._deriv_pinocchio(x, mode)
        self._sync_compiled()
        xd = np.empty(NX)
        lx, lz, th, tk = self._compiled.deriv(
            x, int(mode), self._P, self._u_arr, self._ctx, xd, self._mats, self._vecs
        )
        self._joint_tau = (th, tk)
        return xd, lx, lz

    def _deriv_pinocchio(
        self, x: FloatArray, mode: ContactMode
    ) -> tuple[FloatArray, float, float]:
        """dx/dt in a given mode, and the ground force (lambda_x, lambda_z) [N] (Pinocchio).

        Hot path: scalars are Python floats (numpy scalars are ~5x slower), Pinocchio gets
        the arrays; the foot Jacobian (thesis_velocity_map rows 3-4) is written out.
        """
        xl = x.tolist()
        q = x[IQ]
        v = x[IV]
        v0, v1, v2, v3, v4 = xl[5:10]
        bjh, bjk = self._bj
        p_in = 0.0
        p_diss = bjh * v3 * v3 + bjk * v4 * v4
        act = [0.0] * 7
        if self._hyposea:
            vbus = xl[IBUS]
            i_bus = 0.0
            torques = [0.0, 0.0]
            for k in (0, 1):
                G_er, G_je, K_e2r, r2, l_p, b_e, dry, R_m, K_T, L_m, b_r, I_r = self._ac[k]
                base = IACT[k]
                i_m, th_r, w_r = xl[base], xl[base + 1], xl[base + 2]
                cmd = self._u[k]
                v_a = cmd * vbus if self._duty_input else cmd
                v_a = -vbus if v_a < -vbus else (vbus if v_a > vbus else v_a)
                wj = xl[8 + k]
                th_e = th_r / G_er - G_je * xl[3 + k]
                thd_e = w_r / G_er - G_je * wj
                tau_e = K_e2r * math.sin(th_e) * (r2 * (1.0 - math.cos(th_e)) + l_p) + b_e * thd_e
                fr = dry * math.tanh(w_r / self._dry_v) if dry else 0.0
                act[3 * k] = (v_a - R_m * i_m - K_T * w_r) / L_m
                act[3 * k + 1] = w_r
                act[3 * k + 2] = (K_T * i_m - b_r * w_r - fr - tau_e / G_er) / I_r
                torques[k] = G_je * tau_e - self._bj[k] * wj
                p_in += v_a * i_m
                p_diss += R_m * i_m * i_m + b_r * w_r * w_r + fr * w_r + b_e * thd_e * thd_e
                if vbus > 0.0:
                    i_bus += v_a / vbus * i_m
            if not self._regen:
                dv = -vbus / self._r_bleed if vbus > self._v_nominal else 0.0
                if vbus > self._v_nominal or i_bus < 0.0:
                    dv -= i_bus
                act[6] = dv / self._cap
            th, tk = torques
        else:
            uh, uk = self._u
            th, tk = uh - bjh * v3, uk - bjk * v4
            p_in = uh * v3 + uk * v4
        t0 = t1 = t2 = 0.0
        p_ext = 0.0
        fx_push, fz_push = self._push_force
        if fx_push != 0.0 or fz_push != 0.0:  # a force on the torso CoM, world frame
            sb, cb = math.sin(xl[2]), math.cos(xl[2])
            ab = self._ab
            t0, t1 = fx_push, fz_push
            t2 = -ab * cb * fx_push - ab * sb * fz_push
            p_ext = fx_push * (v0 - ab * cb * v2) + fz_push * (v1 - ab * sb * v2)
        lx = lz = 0.0
        p_contact = 0.0
        model, data = self._model, self._data
        tau = self._tau
        if mode == _FLIGHT or mode == _SOFT_FREE:
            tau[0], tau[1], tau[2], tau[3], tau[4] = t0, t1, t2, th, tk
            acc = pin.aba(model, data, q, v, tau).tolist()
        else:
            ls, lt = self._ls, self._lt
            tt = xl[2] + xl[3]
            ts = tt + xl[4]
            ss, cs, st, ct = math.sin(ts), math.cos(ts), math.sin(tt), math.cos(tt)
            xf = xl[0] + ls * ss + lt * st
            zf = xl[1] - ls * cs - lt * ct
            jxs, jzs = ls * cs, ls * ss  # foot Jacobian: columns knee, and body = hip
            jx2, jz2 = jxs + lt * ct, jzs + lt * st
            wt = v2 + v3  # thigh angular rate [rad/s]
            ws = wt + v4  # shank angular rate [rad/s]
            vfx = v0 + jx2 * wt + jxs * v4
            vfz = v1 + jz2 * wt + jzs * v4
            if mode == _SOFT:
                ax, az = self._anchor
                lz = self._kgp * (az - zf) - self._kgd * vfz
                lx = -self._kgp * (xf - ax) - self._kgd * vfx
                # Coulomb-limited tangential force: continuous at unloading (no chatter)
                limit = self._mu * max(lz, 0.0)
                lx = max(-limit, min(limit, lx))
                g2 = jx2 * lx + jz2 * lz
                tau[0], tau[1], tau[2] = t0 + lx, t1 + lz, t2 + g2
                tau[3], tau[4] = th + g2, tk + jxs * lx + jzs * lz
                acc = pin.aba(model, data, q, v, tau).tolist()
            else:
                tau[0], tau[1], tau[2], tau[3], tau[4] = t0, t1, t2, th, tk
                a0 = pin.aba(model, data, q, v, tau).tolist()
                Minv = pin.computeMinverse(model, data, q)
                J = self._J
                J[0, 2] = J[0, 3] = jx2
                J[0, 4] = jxs
                J[1, 2] = J[1, 3] = jz2
                J[1, 4] = jzs
                m = (Minv @ self._Jt).tolist()  # M^-1 J^T (5x2)
                # Jdot v: centripetal acceleration of the foot; Baumgarte terms on the drift
                om = self._omega_b
                ax, az = self._anchor
                ja_z = a0[1] + jz2 * (a0[2] + a0[3]) + jzs * a0[4]
                bz = ja_z + lcs_w(ls, cs, ws, lt, ct, wt) + 2.0 * om * vfz + om * om * (zf - az)
                A11 = m[1][1] + jz2 * (m[2][1] + m[3][1]) + jzs * m[4][1]
                A10 = m[1][0] + jz2 * (m[2][0] + m[3][0]) + jzs * m[4][0]
                if mode == _STICK:
                    ja_x = a0[0] + jx2 * (a0[2] + a0[3]) + jxs * a0[4]
                    jdx = -ls * ss * ws * ws - lt * st * wt * wt
                    bx = ja_x + jdx + 2.0 * om * vfx + om * om * (xf - ax)
                    A00 = m[0][0] + jx2 * (m[2][0] + m[3][0]) + jxs * m[4][0]
                    A01 = m[0][1] + jx2 * (m[2][1] + m[3][1]) + jxs * m[4][1]
                    det = A00 * A11 - A01 * A10
                    lx = -(A11 * bx - A01 * bz) / det
                    lz = -(-A10 * bx + A00 * bz) / det
                else:  # SLIP: F = lz [-mu s, 1]
                    dxs = -self._slip_mu * self._slip_dir
                    lz = -bz / (A10 * dxs + A11)
                    lx = dxs * lz
                acc = [a0[i] + m[i][0] * lx + m[i][1] * lz for i in range(5)]
            p_contact = lx * vfx + lz * vfz
        xd = np.array([v0, v1, v2, v3, v4, *acc, *act, p_in, p_diss, p_contact, p_ext])
        self._joint_tau = (th, tk)
        return xd, lx, lz

    def _rk4(self, x: FloatArray, h: float, mode: ContactMode) -> FloatArray:
        """One RK4 step of length h [s] in a fixed mode with the held input."""
        if self._compiled is not None:
            self._sync_compiled()
            out = np.empty(NX)
            lx4, lz4, th, tk = self._compiled.rk4(
                x, h, int(mode), self._P, self._u_arr, self._ctx, out
            )
            self._joint_tau = (th, tk)
            self._hint = (out, lx4, lz4)
            return out
        # in-place ufuncs: the 21-element vector arithmetic costs as much as a derivative
        mul, add = np.multiply, np.add
        k1 = self._deriv(x, mode)[0]
        stage = mul(k1, 0.5 * h)
        add(stage, x, out=stage)
        k2 = self._deriv(stage, mode)[0]
        stage = mul(k2, 0.5 * h)
        add(stage, x, out=stage)
        k3 = self._deriv(stage, mode)[0]
        stage = mul(k3, h)
        add(stage, x, out=stage)
        k4, lx4, lz4 = self._deriv(stage, mode)
        out = add(k2, k3)
        mul(out, 2.0, out=out)
        add(out, k1, out=out)
        add(out, k4, out=out)
        mul(out, h / 6.0, out=out)
        add(out, x, out=out)
        self._hint = (out, lx4, lz4)  # the GRF at x + h k3, an O(h^2) neighbour of `out`
        return out

    def _integrate(self, x: FloatArray, h: float, mode: ContactMode) -> FloatArray:
        """RK4 over h with config.substeps sub-steps."""
        n = self.config.substeps
        if n == 1:
            return self._rk4(x, h, mode)
        for _ in range(n):
            x = self._rk4(x, h / n, mode)
        return x

    # ------------------------------------------------------------------ guards / events
    def _guard(self, x: FloatArray, mode: ContactMode) -> tuple[float, EventKind]:
        """The mode's guard (continuous, positive while the mode holds) and its event kind.

        Several conditions combine as their minimum; the kind is the one that is smallest.
        """
        if mode == _FLIGHT:
            xf, zf, *_ = self._foot(x)
            # _lift_offset <= 0: the (Baumgarte-sized, ~1e-9 m) penetration the foot left the
            # ground with, so that leaving does not immediately count as a new touch-down
            return zf - self.config.terrain.height(xf) - self._lift_offset, EventKind.TOUCHDOWN
        if mode == _SOFT:  # loaded until the spring-damper force (3.31) reaches zero
            xf, zf, ss, cs, st, ct = self._foot(x)
            self._fill_jacobian(ss, cs, st, ct)
            vfz = float(self._J[1] @ x[IV])
            return self._kgp * (self._anchor[1] - zf) - self._kgd * vfz, EventKind.SOFT_UNLOAD
        if mode == _SOFT_FREE:
            # unloaded: reload if the force turns positive, leave once the foot is clear of
            # the anchor by SOFT_CLEARANCE (no chatter at grazing)
            xf, zf, ss, cs, st, ct = self._foot(x)
            self._fill_jacobian(ss, cs, st, ct)
            vfz = float(self._J[1] @ x[IV])
            reload = -(self._kgp * (self._anchor[1] - zf) - self._kgd * vfz)
            clear = self._anchor[1] + SOFT_CLEARANCE - zf
            if reload < clear:
                return reload, EventKind.SOFT_RELOAD
            return clear, EventKind.LIFTOFF
        hint, lx, lz = self._hint
        approx = (
            hint is x
            and lz > self._lift_margin
            and (not self.config.friction_slip or abs(lx) < HINT_CONE_RATIO * self._mu * lz)
        )
        if not approx:  # near a guard: the exact force at x
            _, lx, lz = self._deriv(x, mode)
        self._glam = (x, lx, lz, approx)
        value, kind = lz, EventKind.LIFTOFF
        if mode == _STICK:
            if self.config.friction_slip:
                margin = self._mu * lz - abs(lx)
                if margin < value:
                    value, kind = margin, EventKind.SLIP_START
            return value, kind
        # SLIP: the foot keeps sliding in the slip direction
        _, _, ss, cs, st, ct = self._foot(x)
        self._fill_jacobian(ss, cs, st, ct)
        along = self._slip_dir * float(self._J[0] @ x[IV]) + SLIP_STOP_VELOCITY
        if along < value:
            value, kind = along, EventKind.SLIP_STOP
        return value, kind

    def _locate(self, x0: FloatArray, h: float, mode: ContactMode) -> float:
        """Step length s in [0, h] at which the mode's guard crosses zero (Brent)."""
        g0 = self._guard(x0, mode)[0]
        if g0 <= 0.0:
            return 0.0

        def g(s: float) -> float:
            return self._guard(self._integrate(x0, s, mode), mode)[0]

        tol = self.config.event_time_tolerance
        return float(brentq(g, 0.0, h, xtol=tol, rtol=4.0 * np.finfo(float).eps, maxiter=200))

    # ------------------------------------------------------------------ transitions
    def _minv_j(self, q: FloatArray) -> tuple[FloatArray, FloatArray, float, float]:
        """(Minv, Minv J^T, x_f, z_f) at q; self._J holds the foot Jacobian."""
        xf, zf, ss, cs, st, ct = self._foot(q)
        self._fill_jacobian(ss, cs, st, ct)
        Minv = pin.computeMinverse(self._model, self._data, q)
        return Minv, Minv @ self._Jt, xf, zf

    def _kinetic(self, q: FloatArray, v: FloatArray) -> float:
        M = pin.crba(self._model, self._data, q)
        return 0.5 * float(v @ M @ v)

    def _impact(self, x: FloatArray, t: float, kind: EventKind) -> ContactMode:
        """Inelastic impact map (3.43) at a touch-down; return the stance mode it leads to."""
        q, v = x[IQ], x[IV]
        xf, zf, *_ = self._foot(q)
        J = foot_jacobian(q, self._ls, self._lt)
        v_new, lam = impact_map(self._model, self._data, q, v, J)
        Jv = J @ v
        ke0 = self._kinetic(q, v)
        ratio = abs(lam[0]) / (self._mu * lam[1]) if lam[1] > 0.0 else math.inf
        mode = _STICK
        if ratio > 1.0:
            self._events.append(
                ContactEvent(
                    EventKind.FRICTION_VIOLATION,
                    t,
                    xf,
                    zf,
                    float(lam[0]),
                    float(lam[1]),
                    0.0,
                    ratio,
                    'impact impulse outside the friction cone',
                )
            )
            if self.config.friction_slip:
                self._slip_dir = 1.0 if Jv[0] > 0.0 else -1.0
                v_new, lam = sliding_impact_map(
                    self._model, self._data, q, v, J, self._mu, self._slip_dir
                )
                mode = _SLIP
                if self._slip_dir * float(J[0] @ v_new) <= 0.0:  # stopped within the impact
                    v_new, lam = impact_map(self._model, self._data, q, v, J)
                    mode = _STICK
        x[IV] = v_new
        loss = ke0 - self._kinetic(q, v_new)
        self._impact_loss += loss
        self._anchor = (xf, zf)
        self._events.append(
            ContactEvent(kind, t, xf, zf, float(lam[0]), float(lam[1]), loss, ratio)
        )
        if mode == _SLIP:
            self._slip_mu = self._mu
            self._events.append(ContactEvent(EventKind.SLIP_START, t, xf, zf, detail='impact'))
            return mode
        return self._resolve_contact(x, t)

    def _resolve_contact(self, x: FloatArray, t: float, leaving: str = '') -> ContactMode:
        """The consistent contact mode for a foot on the ground with zero normal velocity.

        Stick if its normal force pushes (and, with friction_slip, lies in the cone); flight
        if the free foot would not accelerate into the ground; otherwise the stick solution
        would have to pull the ground and the foot must slide: slip with mu, or frictionless
        if even that cannot push (reported as a FRICTION_VIOLATION 'forced slip').
        """
        xf, zf, ss, cs, st, ct = self._foot(x)
        _, lx, lz = self._deriv(x, _STICK)
        if leaving == 'liftoff':
            lz = min(lz, 0.0)
        elif (
            leaving != 'slip'
            and lz > 0.0
            and (
                not self.config.friction_slip or abs(lx) <= self._mu * lz * (1.0 + CONE_TOLERANCE)
            )
        ):
            return _STICK
        v = x[IV]
        if lz <= 0.0:
            xd = self._deriv(x, _FLIGHT)[0]
            self._fill_jacobian(ss, cs, st, ct)
            wt = v[2] + v[3]
            ws = wt + v[4]
            jdz = self._ls * cs * ws * ws + self._lt * ct * wt * wt
            az_free = float(self._J[1] @ xd[IV]) + jdz
            if az_free >= 0.0 or float(self._J[1] @ v) > 0.0:
                self._events.append(ContactEvent(EventKind.LIFTOFF, t, xf, zf))
                self._lift_offset = min(0.0, zf - self.config.terrain.height(xf))
                return _FLIGHT
        self._slip_dir = -1.0 if lx > 0.0 else 1.0
        self._slip_mu = self._mu
        _, _, lz_slip = self._deriv(x, _SLIP)
        forced = lz <= 0.0
        if lz_slip <= 0.0:
            self._slip_mu = 0.0
        ratio = abs(lx) / (self._mu * lz) if lz > 0.0 else math.inf
        if forced:
            self._events.append(
                ContactEvent(
                    EventKind.FRICTION_VIOLATION,
                    t,
                    xf,
                    zf,
                    lx,
                    lz,
                    0.0,
                    ratio,
                    'forced slip: sticking would pull the ground'
                    + (' (frictionless)' if self._slip_mu == 0.0 else ''),
                )
            )
        self._events.append(ContactEvent(EventKind.SLIP_START, t, xf, zf, lx, lz, 0.0, ratio))
        return _SLIP

    def _transition(self, x: FloatArray, kind: EventKind, t: float) -> ContactMode:
        """Apply the event `kind` at state x (modified in place); return the new mode."""
        xf, zf, *_ = self._foot(x)
        if kind == EventKind.TOUCHDOWN:
            self._lift_offset = 0.0
            h = self.config.terrain.height(xf)
            if abs(zf - h) > 1e-6:  # the guard jumped: the foot hit the side of a box
                self._events.append(
                    ContactEvent(EventKind.WALL_COLLISION, t, xf, zf, detail='foot caught')
                )
            if self.config.contact == 'soft':
                self._anchor = (xf, zf)
                self._events.append(ContactEvent(EventKind.TOUCHDOWN, t, xf, zf))
                return _SOFT
            return self._impact(x, t, EventKind.TOUCHDOWN)
        if kind == EventKind.SOFT_UNLOAD:
            self._anchor = (xf, self._anchor[1])  # the tangential spring lets go
            return _SOFT_FREE
        if kind == EventKind.SOFT_RELOAD:
            self._anchor = (xf, self._anchor[1])
            return _SOFT
        if kind == EventKind.LIFTOFF:
            if self._mode_before == _SOFT_FREE:
                self._events.append(ContactEvent(EventKind.LIFTOFF, t, xf, zf))
                self._lift_offset = min(0.0, zf - self.config.terrain.height(xf))
                return _FLIGHT
            return self._resolve_contact(x, t, 'liftoff')
        if kind == EventKind.SLIP_START:
            return self._resolve_contact(x, t, 'slip')
        if kind == EventKind.SLIP_STOP:
            # the tangential foot velocity crossed zero: stick where it is now, if consistent
            self._anchor = (xf, self._anchor[1])
            self._events.append(ContactEvent(EventKind.SLIP_STOP, t, xf, zf))
            return self._resolve_contact(x, t)
        raise SimStateError(f'no transition for event {kind!r}')

    # ------------------------------------------------------------------ stepping
    def _set_input(self, u: Any) -> None:
        if u is None:
            return
        try:
            values = [float(u[n]) for n in ACTUATOR_NAMES]
        except (KeyError, TypeError, ValueError) as exc:
            raise SimInputError(
                f'step input must map {list(ACTUATOR_NAMES)} to numbers, got {u!r} ({exc})'
            ) from None
        if not (math.isfinite(values[0]) and math.isfinite(values[1])):
            raise SimInputError(f'step input must be finite, got {u!r}')
        if self._hyposea and self.config.hyposea_input == 'duty':
            values = [max(-1.0, min(1.0, val)) for val in values]
        self._u[0], self._u[1] = values

    def _apply_pushes(self) -> None:
        """Impulses due in this step act now; forces held over the step (ZOH)."""
        fx = fz = 0.0
        t, dt = self._t, self.config.dt
        keep = []
        for p in self._pushes:
            if p.duration == 0.0:
                if p.start < t + dt - 1e-12:
                    self._apply_impulse(p.fx, p.fz)
                    continue
            elif p.start < t + dt - 1e-12:
                if t < p.start + p.duration:
                    fx += p.fx
                    fz += p.fz
                else:
                    continue
            keep.append(p)
        self._pushes = keep
        self._push_force = (fx, fz)

    def _apply_impulse(self, px: float, pz: float) -> None:
        """Impulse [N s] on the torso CoM; in stick stance the foot constraint reacts."""
        x = self._x
        q, v = x[IQ], x[IV]
        sb, cb = math.sin(q[2]), math.cos(q[2])
        gen = np.array([px, pz, -self._ab * (cb * px + sb * pz), 0.0, 0.0])
        Minv, MJt, xf, zf = self._minv_j(q)
        ke0 = self._kinetic(q, v)
        v1 = v + Minv @ gen
        ke1 = self._kinetic(q, v1)
        self._impulse_work += ke1 - ke0
        if self._mode in (_STICK, _SLIP):
            lam = -np.linalg.solve(self._J @ MJt, self._J @ v1)
            if lam[1] > 0.0:
                v2 = v1 + MJt @ lam
                self._impact_loss += ke1 - self._kinetic(q, v2)
                v1 = v2
                self._mode = _STICK
            else:
                self._mode = _FLIGHT
                self._events.append(ContactEvent(EventKind.LIFTOFF, self._t, xf, zf, 0, 0))
        x[IV] = v1
        self._torque_cache = (None, 0.0, 0.0, None, (0.0, 0.0))  # x changed in place
        self._events.append(
            ContactEvent(EventKind.PUSH, self._t, xf, zf, px, pz, detail='impulse')
        )

    def step(self, u: Any = None) -> None:
        """Advance one step dt with input u held (zero-order hold).

        u maps 'hip' and 'knee' to joint torques [N m] (actuators='ideal') or to motor
        voltages [V] / PWM duties [-1, 1] (actuators='hyposea', config.hyposea_input);
        None keeps the previous input.
        """
        self._set_input(u)
        self._apply_pushes()
        dt = self.config.dt
        x = self._x
        mode = self._mode
        remaining = dt
        t0 = self._t
        events = 0
        while True:
            x1 = self._integrate(x, remaining, mode)
            g1, kind = self._guard(x1, mode)
            if g1 > 0.0 or (mode == _FLIGHT and g1 > -1e-13 and self._just_left):
                x = x1
                break
            s = self._locate(x, remaining, mode)
            x = self._integrate(x, s, mode) if s > 0.0 else x.copy()
            kind = self._guard(x, mode)[1]
            t_event = t0 + (dt - remaining) + s
            self._mode_before = mode
            mode = self._transition(x, kind, t_event)
            self._just_left = mode == _FLIGHT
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
                xf, zf, *_ = self._foot(x)
                self._events.append(
                    ContactEvent(
                        EventKind.ZENO,
                        t0 + dt,
                        xf,
                        zf,
                        detail=f'{events} events, last {kind.name}',
                    )
                )
                break
        if not self._regen and x[IBUS] < self._v_nominal:
            x[IBUS] = self._v_nominal
        if not self._all_finite(x):
            raise SimStateError(f'non-finite state at t = {t0 + dt:.6f} s: {x}')
        self._x = x
        self._mode = mode
        self._steps += 1
        self._t = self._steps * dt
        self._just_left = False
        self._check_stance_forces()
        self._check_bus()
        self._check_fall()

    def _check_stance_forces(self) -> None:
        """Friction-cone check on the stance force at the end of the step (3.4.7)."""
        if self._mode == _FLIGHT or self._mode == _SOFT_FREE:
            self._in_violation = False
            return
        cached, lx, lz, approx = self._glam
        if cached is not self._x or (
            approx and (lz <= 0.0 or abs(lx) >= HINT_CONE_RATIO * self._mu * lz)
        ):
            _, lx, lz = self._deriv(self._x, self._mode)
        self._lam = (lx, lz)
        if self._mode == _SLIP or lz <= 0.0:
            return
        ratio = abs(lx) / (self._mu * lz)
        if ratio > self._max_friction_ratio:
            self._max_friction_ratio = ratio
        if ratio > 1.0:
            self._friction_violations += 1
            if not self._in_violation:
                xf, zf = self.foot_position()
                self._events.append(
                    ContactEvent(
                        EventKind.FRICTION_VIOLATION,
                        self._t,
                        xf,
                        zf,
                        lx,
                        lz,
                        0.0,
                        ratio,
                        'stance force outside the friction cone',
                    )
                )
            self._in_violation = True
        else:
            self._in_violation = False

    def _check_fall(self) -> None:
        """Report a fall once (FALL event, `fallen`): a knee, hip or head below the terrain.

        Only the foot touches the ground in this model (as in the thesis).
        """
        if self.fallen:
            return
        q = self._x
        tt = q[2] + q[3]
        hip_x, hip_z = q[0], q[1]
        knee_x = hip_x + self._lt * math.sin(tt)
        knee_z = hip_z - self._lt * math.cos(tt)
        head_x = hip_x - self.robot.body.length * math.sin(q[2])
        head_z = hip_z + self.robot.body.length * math.cos(q[2])
        height = self.config.terrain.height
        for name, x, z in (
            ('knee', knee_x, knee_z),
            ('hip', hip_x, hip_z),
            ('head', head_x, head_z),
        ):
            if z < height(x):
                self.fallen = True
                xf, zf = self.foot_position()
                self._events.append(
                    ContactEvent(EventKind.FALL, self._t, xf, zf, detail=f'{name} below ground')
                )
                return

    def _check_bus(self) -> None:
        vbus = self._x[IBUS]
        over = vbus > self._v_max
        if over and not self._overvoltage:
            xf, zf = self.foot_position()
            self._events.append(
                ContactEvent(
                    EventKind.BUS_OVERVOLTAGE, self._t, xf, zf, detail=f'bus {vbus:.2f} V'
                )
            )
        self._overvoltage = over

    # ------------------------------------------------------------------ reset / pushes
    def reset(self, initial: str | SimState | None = 'standing') -> None:
        """Reset time, events and state to a named initial state or an explicit SimState."""
        if initial is None:
            state = SimState(q=tuple(thesis_to_model(0.0, 0.0, 0.0, 0.0, 0.5, self.robot)))
        elif isinstance(initial, SimState):
            state = initial
        else:
            state = self._named_state(initial)
        if len(state.q) != 5 or len(state.v) != 5:
            raise SimStateError(f'initial state needs 5 q and 5 v, got {state}')
        x = np.zeros(NX)
        x[IQ] = state.q
        x[IV] = state.v
        for k, name in enumerate(ACTUATOR_NAMES):
            if not self._hyposea:
                break
            a = self.robot.actuators[name]
            if name in state.actuators:
                x[IACT[k] : IACT[k] + 3] = state.actuators[name]
            else:
                x[IACT[k] + 1] = float(hyposea_rotor_angle(x[3 + k], 0.0, a))
                x[IACT[k] + 2] = a.G_er * a.G_je * x[8 + k]
        x[IBUS] = state.bus_voltage if state.bus_voltage > 0.0 else self._v_nominal
        if not self._all_finite(x):
            raise SimStateError(f'initial state is not finite: {state}')
        self._x = x
        self._t = 0.0
        self._steps = 0
        self._events = []
        self._pushes = []
        self._push_force = (0.0, 0.0)
        self._impact_loss = 0.0
        self._impulse_work = 0.0
        self._friction_violations = 0
        self._max_friction_ratio = 0.0
        self._in_violation = False
        self._overvoltage = False
        self._just_left = False
        self._lift_offset = 0.0
        self.zeno_steps = 0
        self.fallen = False
        self._u = [0.0, 0.0]
        xf, zf = self.foot_position()
        if state.contact == 'stance':
            h = self.config.terrain.height(xf)
            if abs(zf - h) > 1e-9:
                raise SimStateError(
                    f'stance initial state has the foot at z = {zf:.6f} m, terrain at {h:.6f} m'
                )
            self._anchor = (xf, zf)
            self._mode = _SOFT if self.config.contact == 'soft' else _STICK
        elif state.contact == 'flight':
            self._mode = _FLIGHT
        else:
            raise SimStateError(f"initial contact = {state.contact!r}: allowed 'flight', 'stance'")

    def _named_state(self, name: str) -> SimState:
        if name not in self._initial_states:
            raise SimConfigError(
                f'initial_state = {name!r}: allowed {sorted(self._initial_states)}'
            ) from None
        raw = self._initial_states[name]
        try:
            th = [float(raw[k]) for k in ('theta_shank', 'theta_thigh', 'theta_body', 'foot_x')]
            fz = float(raw.get('foot_z', 0.0))
            rates = [
                float(raw.get(k, 0.0))
                for k in (
                    'theta_shank_rate',
                    'theta_thigh_rate',
                    'theta_body_rate',
                    'foot_x_rate',
                    'foot_z_rate',
                )
            ]
            deflection = float(raw.get('spring_deflection', 0.0))
            contact = str(raw.get('contact', 'flight'))
        except (KeyError, TypeError, ValueError) as exc:
            raise SimConfigError(f'initial state {name!r}: bad or missing key {exc}') from None
        z = fz + self.config.terrain.height(th[3])
        q = thesis_to_model(th[0], th[1], th[2], th[3], z, self.robot)
        T = thesis_velocity_map(self.robot, q)
        v = np.linalg.solve(T, np.array(rates))
        acts: dict[str, tuple[float, float, float]] = {}
        if self._hyposea:
            for k, n in enumerate(ACTUATOR_NAMES):
                a = self.robot.actuators[n]
                th_r = float(hyposea_rotor_angle(q[3 + k], deflection, a))
                acts[n] = (0.0, th_r, a.G_er * a.G_je * float(v[3 + k]))
        return SimState(tuple(q), tuple(v), contact, acts)

    def state(self) -> SimState:
        """The current state as a SimState (reset(sim.state()) restores it, not the events)."""
        x = self._x
        acts = (
            {
                n: tuple(float(c) for c in x[IACT[k] : IACT[k] + 3])
                for k, n in enumerate(ACTUATOR_NAMES)
            }
            if self._hyposea
            else {}
        )
        return SimState(
            tuple(float(c) for c in x[IQ]),
            tuple(float(c) for c in x[IV]),
            'stance' if self.in_contact else 'flight',
            acts,  # type: ignore[arg-type]
            float(x[IBUS]),
        )

    def push(
        self, force_x: float, force_z: float, duration: float = 0.0, delay: float = 0.0
    ) -> None:
        """Schedule a push on the torso CoM: impulse [N s] if duration == 0, else force [N]."""
        for name, val in (('force_x', force_x), ('force_z', force_z)):
            if not math.isfinite(val) or abs(val) > 1e4:
                raise SimInputError(f'push {name} = {val}: allowed [-1e4, 1e4]')
        if not (math.isfinite(duration) and 0.0 <= duration <= 60.0):
            raise SimInputError(f'push duration = {duration}: allowed [0, 60] s')
        if not (math.isfinite(delay) and 0.0 <= delay <= 3600.0):
            raise SimInputError(f'push start_delay = {delay}: allowed [0, 3600] s')
        self._pushes.append(_Push(force_x, force_z, duration, self._t + delay))

    # ------------------------------------------------------------------ read-outs
    def energies(self) -> Energies:
        """Stored energies now and the integrated work/dissipation since reset [J]."""
        x = self._x
        q, v = x[IQ], x[IV]
        ke = self._kinetic(q, v)
        com = pin.centerOfMass(self._model, self._data, q)
        pe = self._mass * self._g * float(com[2])
        spring = inductor = rotor = 0.0
        if self._hyposea:
            for k, a in enumerate(self._acts):
                base = IACT[k]
                th_e = x[base + 1] / a.G_er - a.G_je * q[3 + k]
                spring += float(spring_energy(th_e, a))
                inductor += 0.5 * a.L_m * x[base] ** 2
                rotor += 0.5 * a.I_r * x[base + 2] ** 2
        ground = 0.0
        if self._mode == _SOFT:
            xf, zf = self.foot_position()
            ax, az = self._anchor
            ground = 0.5 * self._kgp * ((xf - ax) ** 2 + (zf - az) ** 2)
        return Energies(
            kinetic=ke,
            potential=pe,
            spring=spring,
            inductor=inductor,
            rotor_kinetic=rotor,
            ground=ground,
            work_in=float(x[IW_IN]),
            dissipated=float(x[IW_DISS]),
            contact_work=float(x[IW_CONTACT]),
            external_work=float(x[IW_EXT]) + self._impulse_work,
            impact_loss=self._impact_loss,
        )

    def powers(self) -> Powers:
        """Instantaneous powers [W] at the current state with the held input."""
        xd, _, _ = self._deriv(self._x, self._mode)
        v = self._x[IV]
        return Powers(
            input=float(xd[IW_IN]),
            dissipation=float(xd[IW_DISS]),
            contact=float(xd[IW_CONTACT]),
            external=float(xd[IW_EXT]),
            joint_hip=float(self._joint_tau[0] * v[3]),
            joint_knee=float(self._joint_tau[1] * v[4]),
        )

    def joint_torques(self) -> tuple[float, float]:
        """Torques acting on the hip and knee joints now, incl. joint friction [N m]."""
        key = (self._x, self._u[0], self._u[1], self._mode)
        cached = self._torque_cache
        if cached[0] is key[0] and cached[1:4] == key[1:4]:
            return cached[4]
        self._deriv(self._x, self._mode)
        torques = (float(self._joint_tau[0]), float(self._joint_tau[1]))
        self._torque_cache = (*key, torques)
        return torques

    def actuator_truth(self, name: str) -> ActuatorTruth:
        """Exact state of the HypoSEA `name` (ideal mode: joint values, zero electrics)."""
        if name not in ACTUATOR_NAMES:
            raise SimInputError(f'actuator {name!r}: allowed {list(ACTUATOR_NAMES)}')
        k = ACTUATOR_NAMES.index(name)
        x = self._x
        th_j, w_j = float(x[3 + k]), float(x[8 + k])
        torque = self.joint_torques()[k]
        vbus = float(x[IBUS])
        if not self._hyposea:
            return ActuatorTruth(name, 0.0, 0.0, 0.0, 0.0, 0.0, th_j, w_j, torque, 0.0, 0.0, vbus)
        a = self._acts[k]
        base = IACT[k]
        th_e = x[base + 1] / a.G_er - a.G_je * th_j
        cmd = self._u[k]
        v_a = cmd * vbus if self.config.hyposea_input == 'duty' else cmd
        v_a = max(-vbus, min(vbus, v_a))
        tau_ee = a.K_e * 2 * a.r * math.sin(th_e) * (2 * a.r * (1 - math.cos(th_e)) + a.l_p)
        return ActuatorTruth(
            name,
            float(x[base]),
            float(x[base + 1]),
            float(x[base + 2]),
            float(th_e),
            float(tau_ee),
            th_j,
            w_j,
            torque,
            float(v_a),
            float(v_a / vbus) if vbus > 0 else 0.0,
            vbus,
        )

    def robot_state(self) -> RobotStateData:
        """Ground truth in the fields of jimi_msgs/RobotState."""
        x = self._x
        q, v = x[IQ], x[IV]
        th = model_to_thesis(q, self.robot)
        thd = thesis_velocity_map(self.robot, q) @ v
        model, data = self._model, self._data
        pin.centerOfMass(model, data, q, v)
        com, vcom = data.com[0], data.vcom[0]
        hg = pin.computeCentroidalMomentum(model, data, q, v)
        l_c = -float(hg.angular[1])  # thesis CCW = about world -y
        dx, dz = th[3] - com[0], th[4] - com[2]
        ddx, ddz = thd[3] - vcom[0], thd[4] - vcom[2]
        r2 = dx * dx + dz * dz
        r = math.sqrt(r2)
        gx, gz = self.grf
        return RobotStateData(
            theta_shank=float(th[0]),
            theta_thigh=float(th[1]),
            theta_body=float(th[2]),
            foot_x=float(th[3]),
            foot_z=float(th[4]),
            theta_shank_rate=float(thd[0]),
            theta_thigh_rate=float(thd[1]),
            theta_body_rate=float(thd[2]),
            foot_x_rate=float(thd[3]),
            foot_z_rate=float(thd[4]),
            knee_angle=float(q[4]),
            hip_angle=float(q[3]),
            knee_rate=float(v[4]),
            hip_rate=float(v[3]),
            total_mass=self._mass,
            com_x=float(com[0]),
            com_z=float(com[2]),
            com_x_rate=float(vcom[0]),
            com_z_rate=float(vcom[2]),
            p_cx=self._mass * float(vcom[0]),
            p_cz=self._mass * float(vcom[2]),
            l_c=l_c,
            leg_angle=math.atan2(dx, -dz),
            leg_length=r,
            leg_angle_rate=(-dz * ddx + dx * ddz) / r2,
            leg_length_rate=(dx * ddx + dz * ddz) / r,
            contact=2 if self.in_contact else 1,
            grf_x=gx,
            grf_z=gz,
        )

    def with_config(self, **changes: Any) -> Simulator:
        """A new simulator of the same robot with some settings changed."""
        return Simulator(self.source_robot, replace(self.config, **changes))
