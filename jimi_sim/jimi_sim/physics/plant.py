"""JIMI's continuous dynamics in one contact mode: the rigid body, the HypoSEAs and the bus.

`PlantDynamics.deriv(x, mode)` is dx/dt of the state vector (layout.py) with the input, push
force, contact anchor and slip direction it holds: Pinocchio's ABA in flight (3.4.5), the KKT
system of 3.34 with Baumgarte drift stabilization in stick (the GRF are its multipliers), the
normal constraint with a Coulomb force on the cone edge in slip, the spring-damper ground of
3.30-3.31 in soft contact; each HypoSEA's winding, rotor and spring (4.2-4.6) and the
capacitor bus. Two backends compute the same equations: 'pinocchio' here, 'compiled' (numba)
in compiled.py, checked against each other by the tests. `rk4` integrates a fixed mode; the
hybrid automaton (hybrid.py) decides the modes.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pinocchio as pin

from jimi_description.model import build_model
from jimi_description.params import ACTUATOR_NAMES, RobotParams
from jimi_sim.errors import SimConfigError
from jimi_sim.physics.config import SimConfig
from jimi_sim.physics.layout import IACT, IBUS, IQ, IV, NX, HyposeaConstants
from jimi_sim.physics.types import ContactMode, FloatArray

FootPoint = tuple[float, float, float, float, float, float]
"""(x_f, z_f [m], sin th_s, cos th_s, sin th_t, cos th_t) of a configuration."""

_FLIGHT, _STICK, _SOFT, _SOFT_FREE = (
    ContactMode.FLIGHT,
    ContactMode.STICK,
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


class PlantDynamics:
    """dx/dt of planar JIMI in a given contact mode, and its fixed-mode RK4.

    The held quantities (`u`, `push_force`, `anchor`, `slip_dir`, `slip_mu`) are set by the
    simulator; `joint_tau` and `hint` are outputs of the last evaluation.
    """

    def __init__(self, robot: RobotParams, config: SimConfig) -> None:
        cfg = self.config = config
        self.robot = robot
        self.hyposea = cfg.actuators == 'hyposea'
        self.jimi = build_model(robot)
        self.model = self.jimi.model
        self.data = self.model.createData()
        self.ls, self.lt = robot.shank.length, robot.thigh.length
        self.ab = robot.body.a
        self.mass = robot.total_mass
        self.g = robot.plane_gravity
        self.mu = robot.ground.friction
        self.kgp, self.kgd = robot.ground.stiffness, robot.ground.damping
        self.omega_b = 2.0 * math.pi * cfg.baumgarte_frequency
        self.acts = [robot.actuators[n] for n in ACTUATOR_NAMES] if self.hyposea else []
        if robot.actuators:
            self.bj = tuple(
                robot.actuators[n].b_j if cfg.joint_friction and n in robot.actuators else 0.0
                for n in ACTUATOR_NAMES
            )
            self.v_nominal = min(a.supply_voltage for a in robot.actuators.values())
            self.v_max = min(a.max_voltage for a in robot.actuators.values())
        else:
            self.bj = (0.0, 0.0)
            self.v_nominal, self.v_max = 48.0, 48.0
        self.regen = cfg.supply.regeneration
        self._cap = cfg.supply.capacitance
        self._r_bleed = cfg.supply.bleed_resistance
        self.duty_input = cfg.hyposea_input == 'duty'
        self._dry_v = cfg.dry_friction_velocity
        self._ac = [HyposeaConstants.of(a) for a in self.acts]
        self._tau = np.zeros(5)
        self._substeps = cfg.substeps
        self.compiled: Any = None
        if cfg.dynamics == 'compiled':
            self.compiled = _load_compiled()
            self._P = self.compiled.parameters(
                robot,
                joint_friction=self.bj,
                actuators=self._ac,
                duty_input=self.duty_input,
                regeneration=self.regen,
                dry_friction_velocity=self._dry_v,
                v_nominal=self.v_nominal,
                bleed_resistance=self._r_bleed,
                capacitance=self._cap,
                baumgarte_omega=self.omega_b,
            )
            self._u_arr = np.zeros(2)
            self._ctx = np.zeros(6)  # push F_x, F_z [N], anchor x, z [m], slip, torque
            self._mats = np.empty((self.compiled.N_MATS, 5, 5))  # scratch of deriv()
            self._vecs = np.empty((self.compiled.N_VECS, 5))
        self.J = np.zeros((2, 5))  # foot Jacobian d(x_f, z_f)/dv, rewritten in place
        self.J[0, 0] = self.J[1, 1] = 1.0
        self.Jt = self.J.T
        self.u = [0.0, 0.0]  # held input: joint torques [N m], voltages [V] or duties
        self.push_force = (0.0, 0.0)  # on the torso CoM, world [N]
        self.push_torque = 0.0  # on the torso, about world -y like theta_b [N m]
        self.anchor = (0.0, 0.0)  # stance foot point (soft: the spring's anchor) [m]
        self.slip_dir = 0.0  # sign of the sliding foot velocity
        self.slip_mu = self.mu  # friction coefficient of the current slip (0: forced)
        self.joint_tau = (0.0, 0.0)  # hip, knee torque of the last evaluation [N m]
        # (state, lambda_x, lambda_z) of RK4's last stage: the GRF O(h^2) away from `state`
        self.hint: tuple[FloatArray | None, float, float] = (None, 0.0, 0.0)

    # ------------------------------------------------------------------ kinematics
    def foot(self, q: FloatArray) -> FootPoint:
        """(x_f, z_f, sin th_s, cos th_s, sin th_t, cos th_t) of configuration q."""
        tt = q[2] + q[3]
        ts = tt + q[4]
        ss, cs, st, ct = math.sin(ts), math.cos(ts), math.sin(tt), math.cos(tt)
        ls, lt = self.ls, self.lt
        return q[0] + ls * ss + lt * st, q[1] - ls * cs - lt * ct, ss, cs, st, ct

    def fill_jacobian(self, ss: float, cs: float, st: float, ct: float) -> None:
        """Foot Jacobian d(x_f, z_f)/dv into self.J (thesis_velocity_map rows 3-4)."""
        ls, lt = self.ls, self.lt
        J = self.J
        jx_s, jz_s = ls * cs, ls * ss
        J[0, 0], J[0, 1] = 1.0, 0.0
        J[0, 2] = J[0, 3] = jx_s + lt * ct
        J[0, 4] = jx_s
        J[1, 0], J[1, 1] = 0.0, 1.0
        J[1, 2] = J[1, 3] = jz_s + lt * st
        J[1, 4] = jz_s

    def foot_velocity(self, x: FloatArray) -> tuple[float, float]:
        """World velocity of the foot at state x [m/s]; leaves its Jacobian in self.J."""
        _, _, ss, cs, st, ct = self.foot(x)
        self.fill_jacobian(ss, cs, st, ct)
        fv = self.J @ x[IV]
        return float(fv[0]), float(fv[1])

    def minv_j(self, q: FloatArray) -> tuple[FloatArray, FloatArray, float, float]:
        """(Minv, Minv J^T, x_f, z_f) at q; self.J holds the foot Jacobian."""
        xf, zf, ss, cs, st, ct = self.foot(q)
        self.fill_jacobian(ss, cs, st, ct)
        Minv = pin.computeMinverse(self.model, self.data, q)
        return Minv, Minv @ self.Jt, xf, zf

    def kinetic(self, q: FloatArray, v: FloatArray) -> float:
        """Rigid-body kinetic energy [J]."""
        M = pin.crba(self.model, self.data, q)
        return 0.5 * float(v @ M @ v)

    # ------------------------------------------------------------------ dynamics
    def all_finite(self, x: FloatArray) -> bool:
        """No NaN or inf in x (compiled: no temporary arrays on the hot path)."""
        if self.compiled is not None:
            return bool(self.compiled.all_finite(x))
        return bool(np.all(np.isfinite(x)))

    def _sync_compiled(self) -> None:
        """Copy the held input, push force, anchor and slip direction for compiled code."""
        self._u_arr[0], self._u_arr[1] = self.u
        c = self._ctx
        c[0], c[1] = self.push_force
        c[2], c[3] = self.anchor
        c[4] = -self.slip_mu * self.slip_dir
        c[5] = self.push_torque

    def deriv(self, x: FloatArray, mode: ContactMode) -> tuple[FloatArray, float, float]:
        """dx/dt in a given mode, and the ground force (lambda_x, lambda_z) [N]."""
        if self.compiled is None:
            return self._deriv_pinocchio(x, mode)
        self._sync_compiled()
        xd = np.empty(NX)
        lx, lz, th, tk = self.compiled.deriv(
            x, int(mode), self._P, self._u_arr, self._ctx, xd, self._mats, self._vecs
        )
        self.joint_tau = (th, tk)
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
        bjh, bjk = self.bj
        p_in = 0.0
        p_diss = bjh * v3 * v3 + bjk * v4 * v4
        act = [0.0] * 7
        if self.hyposea:
            vbus = xl[IBUS]
            i_bus = 0.0
            torques = [0.0, 0.0]
            for k in (0, 1):
                c = self._ac[k]
                base = IACT[k]
                i_m, th_r, w_r = xl[base], xl[base + 1], xl[base + 2]
                cmd = self.u[k]
                v_a = cmd * vbus if self.duty_input else cmd
                v_a = -vbus if v_a < -vbus else (vbus if v_a > vbus else v_a)
                wj = xl[8 + k]
                th_e = th_r / c.G_er - c.G_je * xl[3 + k]
                thd_e = w_r / c.G_er - c.G_je * wj
                tau_e = (
                    c.K_e2r * math.sin(th_e) * (c.r2 * (1.0 - math.cos(th_e)) + c.l_p)
                    + c.b_e * thd_e
                )
                fr = c.dry * math.tanh(w_r / self._dry_v) if c.dry else 0.0
                act[3 * k] = (v_a - c.R_m * i_m - c.K_T * w_r) / c.L_m
                act[3 * k + 1] = w_r
                act[3 * k + 2] = (c.K_T * i_m - c.b_r * w_r - fr - tau_e / c.G_er) / c.I_r
                torques[k] = c.G_je * tau_e - self.bj[k] * wj
                p_in += v_a * i_m
                p_diss += c.R_m * i_m * i_m + c.b_r * w_r * w_r + fr * w_r + c.b_e * thd_e * thd_e
                if vbus > 0.0:
                    i_bus += v_a / vbus * i_m
            if not self.regen:
                dv = -vbus / self._r_bleed if vbus > self.v_nominal else 0.0
                if vbus > self.v_nominal or i_bus < 0.0:
                    dv -= i_bus
                act[6] = dv / self._cap
            th, tk = torques
        else:
            uh, uk = self.u
            th, tk = uh - bjh * v3, uk - bjk * v4
            p_in = uh * v3 + uk * v4
        t0 = t1 = t2 = 0.0
        p_ext = 0.0
        fx_push, fz_push = self.push_force
        if fx_push != 0.0 or fz_push != 0.0:  # a force on the torso CoM, world frame
            sb, cb = math.sin(xl[2]), math.cos(xl[2])
            ab = self.ab
            t0, t1 = fx_push, fz_push
            t2 = -ab * cb * fx_push - ab * sb * fz_push
            p_ext = fx_push * (v0 - ab * cb * v2) + fz_push * (v1 - ab * sb * v2)
        if self.push_torque != 0.0:  # a torque on the torso (its angle's generalized force)
            t2 += self.push_torque
            p_ext += self.push_torque * v2
        lx = lz = 0.0
        p_contact = 0.0
        model, data = self.model, self.data
        tau = self._tau
        if mode == _FLIGHT or mode == _SOFT_FREE:
            tau[0], tau[1], tau[2], tau[3], tau[4] = t0, t1, t2, th, tk
            acc = pin.aba(model, data, q, v, tau).tolist()
        else:
            ls, lt = self.ls, self.lt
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
                ax, az = self.anchor
                lz = self.kgp * (az - zf) - self.kgd * vfz
                lx = -self.kgp * (xf - ax) - self.kgd * vfx
                # Coulomb-limited tangential force: continuous at unloading (no chatter)
                limit = self.mu * max(lz, 0.0)
                lx = max(-limit, min(limit, lx))
                g2 = jx2 * lx + jz2 * lz
                tau[0], tau[1], tau[2] = t0 + lx, t1 + lz, t2 + g2
                tau[3], tau[4] = th + g2, tk + jxs * lx + jzs * lz
                acc = pin.aba(model, data, q, v, tau).tolist()
            else:
                tau[0], tau[1], tau[2], tau[3], tau[4] = t0, t1, t2, th, tk
                a0 = pin.aba(model, data, q, v, tau).tolist()
                Minv = pin.computeMinverse(model, data, q)
                J = self.J
                J[0, 2] = J[0, 3] = jx2
                J[0, 4] = jxs
                J[1, 2] = J[1, 3] = jz2
                J[1, 4] = jzs
                m = (Minv @ self.Jt).tolist()  # M^-1 J^T (5x2)
                # Jdot v: centripetal acceleration of the foot; Baumgarte terms on the drift
                om = self.omega_b
                ax, az = self.anchor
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
                    dxs = -self.slip_mu * self.slip_dir
                    lz = -bz / (A10 * dxs + A11)
                    lx = dxs * lz
                acc = [a0[i] + m[i][0] * lx + m[i][1] * lz for i in range(5)]
            p_contact = lx * vfx + lz * vfz
        xd = np.array([v0, v1, v2, v3, v4, *acc, *act, p_in, p_diss, p_contact, p_ext])
        self.joint_tau = (th, tk)
        return xd, lx, lz

    def rk4(self, x: FloatArray, h: float, mode: ContactMode) -> FloatArray:
        """One RK4 step of length h [s] in a fixed mode with the held input."""
        if self.compiled is not None:
            self._sync_compiled()
            out = np.empty(NX)
            lx4, lz4, th, tk = self.compiled.rk4(
                x, h, int(mode), self._P, self._u_arr, self._ctx, out
            )
            self.joint_tau = (th, tk)
            self.hint = (out, lx4, lz4)
            return out
        # in-place ufuncs: the 21-element vector arithmetic costs as much as a derivative
        mul, add = np.multiply, np.add
        k1 = self.deriv(x, mode)[0]
        stage = mul(k1, 0.5 * h)
        add(stage, x, out=stage)
        k2 = self.deriv(stage, mode)[0]
        stage = mul(k2, 0.5 * h)
        add(stage, x, out=stage)
        k3 = self.deriv(stage, mode)[0]
        stage = mul(k3, h)
        add(stage, x, out=stage)
        k4, lx4, lz4 = self.deriv(stage, mode)
        out = add(k2, k3)
        mul(out, 2.0, out=out)
        add(out, k1, out=out)
        add(out, k4, out=out)
        mul(out, h / 6.0, out=out)
        add(out, x, out=out)
        self.hint = (out, lx4, lz4)  # the GRF at x + h k3, an O(h^2) neighbour of `out`
        return out

    def integrate(self, x: FloatArray, h: float, mode: ContactMode) -> FloatArray:
        """RK4 over h with config.substeps sub-steps."""
        n = self._substeps
        if n == 1:
            return self.rk4(x, h, mode)
        for _ in range(n):
            x = self.rk4(x, h / n, mode)
        return x
