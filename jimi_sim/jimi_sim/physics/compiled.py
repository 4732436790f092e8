"""Compiled (numba) hybrid derivative and RK4 step of the simulator: the simulator's hot path.

The same equations as `PlantDynamics._deriv_pinocchio` (plant.py), written out for planar
JIMI so that numba compiles one RK4 step (four derivatives) into machine code:

- rigid-body dynamics M(q) vdot + h(q, v) = tau by Kane's method in absolute link angles
  r = (x_h, z_h, theta_b, theta_t, theta_s), then mapped to the model's joint coordinates by
  the constant incidence T (theta_t = b + hip, theta_s = b + hip + knee): M = T' M_r T,
  h = T' h_r. Each link CoM is hip + sum_j c_j (sin theta_j, -cos theta_j), so
      M_r[xz, j]   = C_j (cos theta_j, sin theta_j),       C_j = sum_i m_i c_ij
      M_r[j, k]    = D_jk cos(theta_j - theta_k) + I_j [j == k], D_jk = sum_i m_i c_ij c_ik
      h_r[x]       = -sum_k C_k sin theta_k w_k^2,   h_r[z] = sum_k C_k cos theta_k w_k^2 + m g
      h_r[j]       = sum_k D_jk sin(theta_j - theta_k) w_k^2 + g C_j sin theta_j
  (tested against Pinocchio's ABA / computeMinverse to round-off in test_sim_compiled.py);
- the HypoSEA electromechanics (4.2-4.6), joint friction, the torso push, and the stance
  modes (KKT 3.34 with Baumgarte terms, slip on the cone edge, soft ground 3.30-3.31).

Pinocchio stays the reference: impacts, energies and the `dynamics: pinocchio` setting use it.
`parameters(...)` packs the robot into the float array the compiled functions read.
"""

from __future__ import annotations

import math

from numba import njit
import numpy as np

from jimi_description.params import RobotParams
from jimi_sim.physics.layout import NX, HyposeaConstants

# ---- layout of the parameter array P (indices) --------------------------------------------
P_LS, P_LT, P_AB = 0, 1, 2  # shank and thigh lengths, body CoM above the hip [m]
P_MASS, P_G = 3, 4  # total mass [kg], gravity [m/s^2]
P_C = 5  # C_b, C_t, C_s [kg m]
P_D = 8  # D (3x3, row-major) [kg m^2]
P_I = 17  # link inertias I_b, I_t, I_s [kg m^2]
P_BJ = 20  # joint viscous friction hip, knee [N m s/rad]
P_FLAGS = 22  # hyposea, duty input, regeneration (1.0 / 0.0)
P_DRY_V = 25  # tanh smoothing velocity of rotor dry friction [rad/s]
P_V_NOM, P_R_BLEED, P_CAP = 26, 27, 28  # supply: nominal [V], bleed [Ohm], capacitance [F]
P_KGP, P_KGD, P_MU, P_OMEGA = 29, 30, 31, 32  # soft ground [N/m, N s/m], mu, Baumgarte [rad/s]
P_ACT = 33  # two blocks of N_ACT actuator constants (hip, knee), as layout.HyposeaConstants
N_ACT = len(HyposeaConstants._fields)
N_P = P_ACT + 2 * N_ACT

# workspace of deriv(): matrices Mr, Mr T, M, L; vectors (rows of `vecs`)
N_MATS = 4
V_HR, V_H, V_TAU, V_RHS, V_ACC, V_A0, V_JROW, V_MX, V_MZ, V_Y = range(10)
N_VECS = 10
FLIGHT, STICK, SLIP, SOFT, SOFT_FREE = 0, 1, 2, 3, 4  # ContactMode values


def parameters(
    robot: RobotParams,
    *,
    joint_friction: tuple[float, float],
    actuators: list[HyposeaConstants],
    duty_input: bool,
    regeneration: bool,
    dry_friction_velocity: float,
    v_nominal: float,
    bleed_resistance: float,
    capacitance: float,
    baumgarte_omega: float,
) -> np.ndarray:
    """The parameter array of the compiled derivative (layout: the P_* indices above)."""
    s, t, b = robot.shank, robot.thigh, robot.body
    # CoM offsets c_ij along (sin theta_j, -cos theta_j) from the hip, j = body, thigh, shank
    coeff = np.array(
        [
            [-b.a, 0.0, 0.0],  # body CoM: a_b up the body axis
            [0.0, t.b, 0.0],  # thigh CoM: b_t down the thigh
            [0.0, t.length, s.b],  # shank CoM: below the knee by b_s
        ]
    )
    masses = np.array([b.mass, t.mass, s.mass])
    P = np.zeros(N_P)
    P[P_LS], P[P_LT], P[P_AB] = s.length, t.length, b.a
    P[P_MASS], P[P_G] = masses.sum(), robot.plane_gravity
    P[P_C : P_C + 3] = masses @ coeff
    P[P_D : P_D + 9] = ((coeff.T * masses) @ coeff).ravel()
    P[P_I : P_I + 3] = b.inertia, t.inertia, s.inertia
    P[P_BJ : P_BJ + 2] = joint_friction
    P[P_FLAGS] = 1.0 if actuators else 0.0
    P[P_FLAGS + 1] = 1.0 if duty_input else 0.0
    P[P_FLAGS + 2] = 1.0 if regeneration else 0.0
    P[P_DRY_V] = dry_friction_velocity
    P[P_V_NOM], P[P_R_BLEED], P[P_CAP] = v_nominal, bleed_resistance, capacitance
    P[P_KGP], P[P_KGD] = robot.ground.stiffness, robot.ground.damping
    P[P_MU], P[P_OMEGA] = robot.ground.friction, baumgarte_omega
    for k, consts in enumerate(actuators):
        P[P_ACT + k * N_ACT : P_ACT + (k + 1) * N_ACT] = consts
    return P


@njit(cache=True, fastmath=False)
def _mass_bias(
    x: np.ndarray, P: np.ndarray, M: np.ndarray, h: np.ndarray, mats: np.ndarray, vecs: np.ndarray
) -> None:
    """M(q) (5x5) and the Coriolis + gravity vector h(q, v) in model coordinates."""
    th = (x[2], x[2] + x[3], x[2] + x[3] + x[4])
    w = (x[7], x[7] + x[8], x[7] + x[8] + x[9])
    c = (math.cos(th[0]), math.cos(th[1]), math.cos(th[2]))
    s = (math.sin(th[0]), math.sin(th[1]), math.sin(th[2]))
    mass, g = P[P_MASS], P[P_G]
    Mr = mats[0]
    A = mats[1]  # Mr T
    hr = vecs[V_HR]
    Mr[:, :] = 0.0
    hr[:] = 0.0
    Mr[0, 0] = Mr[1, 1] = mass
    hr[1] = mass * g
    for j in range(3):
        Cj = P[P_C + j]
        Mr[0, 2 + j] = Mr[2 + j, 0] = Cj * c[j]
        Mr[1, 2 + j] = Mr[2 + j, 1] = Cj * s[j]
        hr[0] -= Cj * s[j] * w[j] * w[j]
        hr[1] += Cj * c[j] * w[j] * w[j]
        acc = g * Cj * s[j]
        for k in range(3):
            D = P[P_D + 3 * j + k]
            Mr[2 + j, 2 + k] = D * (c[j] * c[k] + s[j] * s[k])
            acc += D * (s[j] * c[k] - c[j] * s[k]) * w[k] * w[k]
        Mr[2 + j, 2 + j] += P[P_I + j]
        hr[2 + j] = acc
    # T maps v to r-dot: columns b -> (tb, tt, ts), hip -> (tt, ts), knee -> ts
    # M = T' Mr T: column/row sums over the absolute angles that each joint moves
    for i in range(5):
        A[i, 0] = Mr[i, 0]
        A[i, 1] = Mr[i, 1]
        A[i, 4] = Mr[i, 4]
        A[i, 3] = Mr[i, 3] + Mr[i, 4]
        A[i, 2] = Mr[i, 2] + A[i, 3]
    for j in range(5):
        M[0, j] = A[0, j]
        M[1, j] = A[1, j]
        M[4, j] = A[4, j]
        M[3, j] = A[3, j] + A[4, j]
        M[2, j] = A[2, j] + M[3, j]
    h[0], h[1], h[4] = hr[0], hr[1], hr[4]
    h[3] = hr[3] + hr[4]
    h[2] = hr[2] + h[3]


@njit(cache=True)
def _cholesky(M: np.ndarray, L: np.ndarray) -> None:
    """Lower Cholesky factor of the (SPD) 5x5 mass matrix into L."""
    for j in range(5):
        d = M[j, j]
        for k in range(j):
            d -= L[j, k] * L[j, k]
        d = math.sqrt(d)
        L[j, j] = d
        for i in range(j + 1, 5):
            acc = M[i, j]
            for k in range(j):
                acc -= L[i, k] * L[j, k]
            L[i, j] = acc / d


@njit(cache=True)
def _solve(L: np.ndarray, b: np.ndarray, out: np.ndarray, y: np.ndarray) -> None:
    """Solve M out = b with M = L L' (y: scratch of 5)."""
    for i in range(5):
        acc = b[i]
        for k in range(i):
            acc -= L[i, k] * y[k]
        y[i] = acc / L[i, i]
    for i in range(4, -1, -1):
        acc = y[i]
        for k in range(i + 1, 5):
            acc -= L[k, i] * out[k]
        out[i] = acc / L[i, i]


@njit(cache=True)
def deriv(
    x: np.ndarray,
    mode: int,
    P: np.ndarray,
    u: np.ndarray,
    ctx: np.ndarray,
    xd: np.ndarray,
    mats: np.ndarray,
    vecs: np.ndarray,
) -> tuple[float, float, float, float]:
    """dx/dt into xd; return the ground force (lambda_x, lambda_z) [N] and the joint torques.

    u: (hip, knee) input (torques [N m], or motor voltages [V] / duties);
    ctx: (push F_x, push F_z [N], anchor x, anchor z [m], slip F_x / F_z ratio -mu s);
    mats, vecs: scratch (N_MATS x 5 x 5, N_VECS x 5), so that no step allocates.
    """
    v0, v1, v2, v3, v4 = x[5], x[6], x[7], x[8], x[9]
    bjh, bjk = P[P_BJ], P[P_BJ + 1]
    p_in = 0.0
    p_diss = bjh * v3 * v3 + bjk * v4 * v4
    for i in range(10, 17):
        xd[i] = 0.0
    if P[P_FLAGS] > 0.0:
        vbus = x[16]
        i_bus = 0.0
        th = tk = 0.0
        for k in range(2):
            o = P_ACT + k * N_ACT
            G_er, G_je, K_e2r, r2 = P[o], P[o + 1], P[o + 2], P[o + 3]
            l_p, b_e, dry, R_m = P[o + 4], P[o + 5], P[o + 6], P[o + 7]
            K_T, L_m, b_r, I_r = P[o + 8], P[o + 9], P[o + 10], P[o + 11]
            base = 10 + 3 * k
            i_m, th_r, w_r = x[base], x[base + 1], x[base + 2]
            v_a = u[k] * vbus if P[P_FLAGS + 1] > 0.0 else u[k]
            v_a = -vbus if v_a < -vbus else (vbus if v_a > vbus else v_a)
            wj = x[8 + k]
            th_e = th_r / G_er - G_je * x[3 + k]
            thd_e = w_r / G_er - G_je * wj
            tau_e = K_e2r * math.sin(th_e) * (r2 * (1.0 - math.cos(th_e)) + l_p) + b_e * thd_e
            fr = dry * math.tanh(w_r / P[P_DRY_V]) if dry != 0.0 else 0.0
            xd[base] = (v_a - R_m * i_m - K_T * w_r) / L_m
            xd[base + 1] = w_r
            xd[base + 2] = (K_T * i_m - b_r * w_r - fr - tau_e / G_er) / I_r
            if k == 0:
                th = G_je * tau_e - bjh * wj
            else:
                tk = G_je * tau_e - bjk * wj
            p_in += v_a * i_m
            p_diss += R_m * i_m * i_m + b_r * w_r * w_r + fr * w_r + b_e * thd_e * thd_e
            if vbus > 0.0:
                i_bus += v_a / vbus * i_m
        if P[P_FLAGS + 2] == 0.0:
            vnom = P[P_V_NOM]
            dv = -vbus / P[P_R_BLEED] if vbus > vnom else 0.0
            if vbus > vnom or i_bus < 0.0:
                dv -= i_bus
            xd[16] = dv / P[P_CAP]
    else:
        th, tk = u[0] - bjh * v3, u[1] - bjk * v4
        p_in = u[0] * v3 + u[1] * v4
    tau = vecs[V_TAU]
    tau[:] = 0.0
    p_ext = 0.0
    fxp, fzp = ctx[0], ctx[1]
    if fxp != 0.0 or fzp != 0.0:  # a force on the torso CoM, world frame
        sb, cb = math.sin(x[2]), math.cos(x[2])
        ab = P[P_AB]
        tau[0], tau[1] = fxp, fzp
        tau[2] = -ab * cb * fxp - ab * sb * fzp
        p_ext = fxp * (v0 - ab * cb * v2) + fzp * (v1 - ab * sb * v2)
    if ctx[5] != 0.0:  # a torque on the torso (its angle's generalized force)
        tau[2] += ctx[5]
        p_ext += ctx[5] * v2
    tau[3], tau[4] = th, tk
    M, L = mats[2], mats[3]
    hb, rhs, acc, y = vecs[V_H], vecs[V_RHS], vecs[V_ACC], vecs[V_Y]
    _mass_bias(x, P, M, hb, mats, vecs)
    _cholesky(M, L)
    lx = lz = 0.0
    p_contact = 0.0
    if mode == FLIGHT or mode == SOFT_FREE:
        for i in range(5):
            rhs[i] = tau[i] - hb[i]
        _solve(L, rhs, acc, y)
    else:
        ls, lt = P[P_LS], P[P_LT]
        tt = x[2] + x[3]
        ts = tt + x[4]
        ss, cs, st, ct = math.sin(ts), math.cos(ts), math.sin(tt), math.cos(tt)
        xf = x[0] + ls * ss + lt * st
        zf = x[1] - ls * cs - lt * ct
        jxs, jzs = ls * cs, ls * ss  # foot Jacobian: columns knee, and body = hip
        jx2, jz2 = jxs + lt * ct, jzs + lt * st
        wt = v2 + v3
        ws = wt + v4
        vfx = v0 + jx2 * wt + jxs * v4
        vfz = v1 + jz2 * wt + jzs * v4
        if mode == SOFT:
            kgp, kgd = P[P_KGP], P[P_KGD]
            lz = kgp * (ctx[3] - zf) - kgd * vfz
            lx = -kgp * (xf - ctx[2]) - kgd * vfx
            limit = P[P_MU] * max(lz, 0.0)  # Coulomb-limited tangential force
            lx = max(-limit, min(limit, lx))
            g2 = jx2 * lx + jz2 * lz
            tau[0] += lx
            tau[1] += lz
            tau[2] += g2
            tau[3] += g2
            tau[4] += jxs * lx + jzs * lz
            for i in range(5):
                rhs[i] = tau[i] - hb[i]
            _solve(L, rhs, acc, y)
        else:
            a0, jrow = vecs[V_A0], vecs[V_JROW]
            mx, mz = vecs[V_MX], vecs[V_MZ]  # M^-1 J_x', M^-1 J_z'
            for i in range(5):
                rhs[i] = tau[i] - hb[i]
            _solve(L, rhs, a0, y)
            jrow[0], jrow[1], jrow[2], jrow[3], jrow[4] = 1.0, 0.0, jx2, jx2, jxs
            _solve(L, jrow, mx, y)
            jrow[0], jrow[1], jrow[2], jrow[3], jrow[4] = 0.0, 1.0, jz2, jz2, jzs
            _solve(L, jrow, mz, y)
            om = P[P_OMEGA]
            ja_z = a0[1] + jz2 * (a0[2] + a0[3]) + jzs * a0[4]
            lcs = ls * cs * ws * ws + lt * ct * wt * wt  # (Jdot v)_z
            bz = ja_z + lcs + 2.0 * om * vfz + om * om * (zf - ctx[3])
            A11 = mz[1] + jz2 * (mz[2] + mz[3]) + jzs * mz[4]
            A10 = mx[1] + jz2 * (mx[2] + mx[3]) + jzs * mx[4]
            if mode == STICK:
                ja_x = a0[0] + jx2 * (a0[2] + a0[3]) + jxs * a0[4]
                jdx = -ls * ss * ws * ws - lt * st * wt * wt
                bx = ja_x + jdx + 2.0 * om * vfx + om * om * (xf - ctx[2])
                A00 = mx[0] + jx2 * (mx[2] + mx[3]) + jxs * mx[4]
                A01 = mz[0] + jx2 * (mz[2] + mz[3]) + jxs * mz[4]
                det = A00 * A11 - A01 * A10
                lx = -(A11 * bx - A01 * bz) / det
                lz = -(-A10 * bx + A00 * bz) / det
            else:  # SLIP: F = lz [-mu s, 1]
                dxs = ctx[4]
                lz = -bz / (A10 * dxs + A11)
                lx = dxs * lz
            for i in range(5):
                acc[i] = a0[i] + mx[i] * lx + mz[i] * lz
        p_contact = lx * vfx + lz * vfz
    for i in range(5):
        xd[i] = x[5 + i]
        xd[5 + i] = acc[i]
    xd[17], xd[18], xd[19], xd[20] = p_in, p_diss, p_contact, p_ext
    return lx, lz, th, tk


@njit(cache=True)
def rk4(
    x: np.ndarray,
    h: float,
    mode: int,
    P: np.ndarray,
    u: np.ndarray,
    ctx: np.ndarray,
    out: np.ndarray,
) -> tuple[float, float, float, float]:
    """One RK4 step of length h [s] into out; return deriv()'s forces/torques at x + h k3."""
    ks = np.empty((5, NX))  # k1..k4 and the stage state
    mats = np.empty((N_MATS, 5, 5))
    vecs = np.empty((N_VECS, 5))
    k1, k2, k3, k4, stage = ks[0], ks[1], ks[2], ks[3], ks[4]
    deriv(x, mode, P, u, ctx, k1, mats, vecs)
    for i in range(NX):
        stage[i] = x[i] + 0.5 * h * k1[i]
    deriv(stage, mode, P, u, ctx, k2, mats, vecs)
    for i in range(NX):
        stage[i] = x[i] + 0.5 * h * k2[i]
    deriv(stage, mode, P, u, ctx, k3, mats, vecs)
    for i in range(NX):
        stage[i] = x[i] + h * k3[i]
    res = deriv(stage, mode, P, u, ctx, k4, mats, vecs)
    for i in range(NX):
        out[i] = x[i] + h / 6.0 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i])
    return res


@njit(cache=True)
def all_finite(x: np.ndarray) -> bool:
    """True if no entry of x is NaN or infinite."""
    for value in x:
        if not math.isfinite(value):
            return False
    return True
