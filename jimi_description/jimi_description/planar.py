"""Compiled (numba) rigid-body quantities of planar JIMI: the 1 kHz path's kinematics and dynamics.

The controller and the state estimator evaluate, at every control period, the mass matrix, the
bias forces, the foot and CoM kinematics and the centroidal momentum of one (q, v). Through
Pinocchio's Python bindings that is a dozen calls and ~100 us of binding and small-array
overhead; written out for this 3-link planar chain and compiled, one call takes a few us.
Pinocchio (`jimi_description.model`) stays the reference: `test_description_planar.py` checks
every quantity here against it on random states.

Conventions of `jimi_description.model`: q = [x_h, z_h, theta_b, hip, knee], v = dq/dt; the
absolute link angles are theta_b, theta_t = theta_b + hip, theta_s = theta_t + knee (thesis
CCW, a rotation about world -y). Every point of the chain is

    p = hip + sum_j c_j u_j,   u_j = (sin theta_j, -cos theta_j)   (j = body, thigh, shank)

(the link's local +z is -u_j), so dp/dtheta_j = c_j (cos theta_j, sin theta_j) and the drift
(acceleration at qdd = 0) is sum_j c_j w_j^2 (-sin theta_j, cos theta_j), w the absolute
rates. With point-mass links plus rotary inertia, Lagrange's equations give

    M = sum_i m_i J_i^T J_i + I_i Jw_i^T Jw_i,   nle = sum_i m_i J_i^T (drift_i + (0, g))

(Jw_i is constant), the same as Pinocchio's crba and nonLinearEffects (no joint friction).

`evaluate(q, v, P, out)` fills the flat array `out` (layout: the O_* offsets); `Planar`
wraps the parameter array and hands out named views.
"""

from __future__ import annotations

import math

from numba import njit
import numpy as np
from numpy.typing import NDArray

from jimi_description.params import RobotParams

FloatArray = NDArray[np.float64]

NQ = 5

# ---- parameter array P ----------------------------------------------------------------
# Per link i (body, thigh, shank): mass, rotary inertia, CoM coefficients on u_b, u_t, u_s.
P_MASS, P_INERTIA, P_COEF = 0, 3, 6  # m_i [kg]; I_i [kg m^2]; c_ij (3x3, row i) [m]
P_FOOT = 15  # foot coefficients on u_b, u_t, u_s [m]
P_GRAVITY = 18  # [m/s^2]
P_TOTAL_MASS = 19  # [kg]
N_P = 20

# ---- output layout -----------------------------------------------------------------------
O_M = 0  # joint-space inertia (5x5, row-major) [kg, kg m, kg m^2]
O_NLE = 25  # C(q, v) v + g(q) (5) [N, N m]; no joint friction
O_FOOT = 30  # foot position (x, z) [m]
O_FOOT_VEL = 32  # [m/s]
O_J_FOOT = 34  # d foot / dq (2x5)
O_JDV_FOOT = 44  # foot drift (x, z) [m/s^2]
O_COM = 46  # CoM (x, z) [m]
O_COM_VEL = 48  # [m/s]
O_J_COM = 50  # d com / dq (2x5)
O_JDV_COM = 60  # CoM drift [m/s^2]
O_L_C = 62  # angular momentum about the CoM, thesis CCW [kg m^2/s]
O_A_G = 63  # centroidal map rows (p_x, p_z, L_y about world +y) (3x5), Pinocchio's A_g
O_LINK_COM = 78  # CoM (x, z) of body, thigh, shank (3x2) [m]
N_OUT = 84


def pack(params: RobotParams) -> FloatArray:
    """The parameter array of a robot (layout P_*)."""
    links = (params.body, params.thigh, params.shank)
    lt, ls = params.thigh.length, params.shank.length
    P = np.zeros(N_P)
    for i, link in enumerate(links):
        P[P_MASS + i] = link.mass
        P[P_INERTIA + i] = link.inertia
    # body CoM a_b above the hip; thigh CoM b_t below it; shank CoM b_s below the knee
    coef = np.array(
        [[-params.body.a, 0.0, 0.0], [0.0, params.thigh.b, 0.0], [0.0, lt, params.shank.b]]
    )
    P[P_COEF : P_COEF + 9] = coef.ravel()
    P[P_FOOT : P_FOOT + 3] = (0.0, lt, ls)
    P[P_GRAVITY] = params.plane_gravity
    P[P_TOTAL_MASS] = sum(link.mass for link in links)
    return P


@njit(cache=True)
def _point(
    c0: float,
    c1: float,
    c2: float,
    x: float,
    z: float,
    s: tuple[float, float, float],
    co: tuple[float, float, float],
    w: tuple[float, float, float],
    J: np.ndarray,
    pos: np.ndarray,
    drift: np.ndarray,
) -> None:
    """Position, Jacobian (2x5) and drift of the point hip + sum_j c_j u_j."""
    c = (c0, c1, c2)
    pos[0] = x
    pos[1] = z
    drift[0] = 0.0
    drift[1] = 0.0
    col = np.zeros((2, 3))  # d p / d theta_j
    for j in range(3):
        pos[0] += c[j] * s[j]
        pos[1] -= c[j] * co[j]
        col[0, j] = c[j] * co[j]
        col[1, j] = c[j] * s[j]
        drift[0] -= c[j] * s[j] * w[j] * w[j]
        drift[1] += c[j] * co[j] * w[j] * w[j]
    for r in range(2):
        J[r, 0] = 1.0 if r == 0 else 0.0
        J[r, 1] = 1.0 if r == 1 else 0.0
        J[r, 4] = col[r, 2]
        J[r, 3] = col[r, 1] + col[r, 2]
        J[r, 2] = col[r, 0] + J[r, 3]


@njit(cache=True)
def evaluate(q: np.ndarray, v: np.ndarray, P: np.ndarray, out: np.ndarray) -> None:
    """Fill `out` (N_OUT) with every rigid-body quantity at (q, v) (layout O_*)."""
    tb = q[2]
    tt = tb + q[3]
    ts = tt + q[4]
    s = (math.sin(tb), math.sin(tt), math.sin(ts))
    co = (math.cos(tb), math.cos(tt), math.cos(ts))
    w = (v[2], v[2] + v[3], v[2] + v[3] + v[4])
    g = P[P_GRAVITY]
    mass = P[P_TOTAL_MASS]
    for k in range(N_OUT):
        out[k] = 0.0
    M = out[O_M : O_M + 25].reshape((5, 5))
    nle = out[O_NLE : O_NLE + 5]
    J_com = out[O_J_COM : O_J_COM + 10].reshape((2, 5))
    Jl = np.zeros((2, 5))
    pos = np.zeros(2)
    drift = np.zeros(2)
    a_l = np.zeros(5)  # angular momentum row (thesis CCW) about the world origin
    com = np.zeros(2)
    jdv_com = np.zeros(2)
    for i in range(3):
        m = P[P_MASS + i]
        base = P_COEF + 3 * i
        _point(P[base], P[base + 1], P[base + 2], q[0], q[1], s, co, w, Jl, pos, drift)
        out[O_LINK_COM + 2 * i] = pos[0]
        out[O_LINK_COM + 2 * i + 1] = pos[1]
        for a in range(5):
            for b in range(5):
                M[a, b] += m * (Jl[0, a] * Jl[0, b] + Jl[1, a] * Jl[1, b])
            nle[a] += m * (Jl[0, a] * drift[0] + Jl[1, a] * (drift[1] + g))
            J_com[0, a] += m * Jl[0, a]
            J_com[1, a] += m * Jl[1, a]
            a_l[a] += m * (pos[0] * Jl[1, a] - pos[1] * Jl[0, a])  # r x (J v), CCW
        com[0] += m * pos[0]
        com[1] += m * pos[1]
        jdv_com[0] += m * drift[0]
        jdv_com[1] += m * drift[1]
        # rotary inertia: w_i = v_2 + ... + v_(2+i)
        inertia = P[P_INERTIA + i]
        for a in range(2, 3 + i):
            a_l[a] += inertia
            for b in range(2, 3 + i):
                M[a, b] += inertia
    for r in range(2):
        com[r] /= mass
        jdv_com[r] /= mass
        out[O_COM + r] = com[r]
        out[O_JDV_COM + r] = jdv_com[r]
        for a in range(5):
            J_com[r, a] /= mass
    # about the CoM: L_c = L_o - c x p (p = m J_com v)
    for a in range(5):
        a_l[a] -= mass * (com[0] * J_com[1, a] - com[1] * J_com[0, a])
    A_g = out[O_A_G : O_A_G + 15].reshape((3, 5))
    L = 0.0
    cv0 = 0.0
    cv1 = 0.0
    for a in range(5):
        A_g[0, a] = mass * J_com[0, a]
        A_g[1, a] = mass * J_com[1, a]
        A_g[2, a] = -a_l[a]  # about world +y
        L += a_l[a] * v[a]
        cv0 += J_com[0, a] * v[a]
        cv1 += J_com[1, a] * v[a]
    out[O_L_C] = L
    out[O_COM_VEL] = cv0
    out[O_COM_VEL + 1] = cv1
    J_foot = out[O_J_FOOT : O_J_FOOT + 10].reshape((2, 5))
    _point(P[P_FOOT], P[P_FOOT + 1], P[P_FOOT + 2], q[0], q[1], s, co, w, J_foot, pos, drift)
    out[O_FOOT] = pos[0]
    out[O_FOOT + 1] = pos[1]
    out[O_JDV_FOOT] = drift[0]
    out[O_JDV_FOOT + 1] = drift[1]
    for r in range(2):
        acc = 0.0
        for a in range(5):
            acc += J_foot[r, a] * v[a]
        out[O_FOOT_VEL + r] = acc


@njit(cache=True)
def leg(q: np.ndarray, P: np.ndarray, out: np.ndarray, J: np.ndarray) -> None:
    """Virtual leg r = foot - CoM (x, z) [m] into out (2) and dr/dq (2x5) into J."""
    tb = q[2]
    tt = tb + q[3]
    ts = tt + q[4]
    s = (math.sin(tb), math.sin(tt), math.sin(ts))
    co = (math.cos(tb), math.cos(tt), math.cos(ts))
    w = (0.0, 0.0, 0.0)
    mass = P[P_TOTAL_MASS]
    Jl = np.zeros((2, 5))
    pos = np.zeros(2)
    drift = np.zeros(2)
    _point(P[P_FOOT], P[P_FOOT + 1], P[P_FOOT + 2], 0.0, 0.0, s, co, w, J, out, drift)
    for i in range(3):
        f = P[P_MASS + i] / mass
        base = P_COEF + 3 * i
        _point(P[base], P[base + 1], P[base + 2], 0.0, 0.0, s, co, w, Jl, pos, drift)
        for r in range(2):
            out[r] -= f * pos[r]
            for a in range(5):
                J[r, a] -= f * Jl[r, a]


@njit(cache=True)
def leg_ik(
    q: np.ndarray, target: np.ndarray, knee_sign: float, P: np.ndarray, out: np.ndarray
) -> None:
    """[hip, knee] placing the leg (foot - CoM) at `target` (x, z) [m]: damped Newton.

    At most 4 steps from q's joints (jimi_control's flight IK, the same updates): each solves
    (Jj' Jj + 1e-4 I) dq = Jj' err on the joint columns of the leg Jacobian, and keeps the
    knee on its branch at least 0.05 rad from straight. Writes [hip, knee] into out.
    """
    x = q.copy()
    r = np.empty(2)
    J = np.zeros((2, 5))
    for _ in range(4):
        J[:, :] = 0.0
        leg(x, P, r, J)
        e0, e1 = target[0] - r[0], target[1] - r[1]
        a, b, c, d = J[0, 3], J[0, 4], J[1, 3], J[1, 4]  # Jj = [[a, b], [c, d]]
        m00 = a * a + c * c + 1e-4
        m01 = a * b + c * d
        m11 = b * b + d * d + 1e-4
        g0, g1 = a * e0 + c * e1, b * e0 + d * e1
        det = m00 * m11 - m01 * m01
        x[3] += (m11 * g0 - m01 * g1) / det
        x[4] += (m00 * g1 - m01 * g0) / det
        if x[4] * knee_sign < 0.05:  # never across (or onto) the straight leg
            x[4] = 0.05 * knee_sign
        if math.hypot(e0, e1) < 1e-5:
            break
    out[0] = x[3]
    out[1] = x[4]


class Planar:
    """One robot's packed parameters and a workspace; named results of `evaluate`."""

    def __init__(self, params: RobotParams):
        """Pack the robot once."""
        self.P = pack(params)
        self.mass = float(self.P[P_TOTAL_MASS])
        self.gravity = float(self.P[P_GRAVITY])

    def evaluate(self, q: FloatArray, v: FloatArray) -> FloatArray:
        """A fresh output array (N_OUT, layout O_*) at (q, v) (float64 arrays of 5)."""
        out = np.empty(N_OUT)
        evaluate(q, v, self.P, out)
        return out

    def leg(self, q: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Virtual leg foot - CoM (x, z) [m] at q and its Jacobian (2x5)."""
        r = np.empty(2)
        J = np.zeros((2, NQ))
        leg(q, self.P, r, J)
        return r, J


def mass_matrix(out: FloatArray) -> FloatArray:
    """M (5x5) view of an output array."""
    return out[O_M : O_M + 25].reshape(5, 5)


def block(out: FloatArray, offset: int, rows: int, cols: int = 0) -> FloatArray:
    """A (rows,) or (rows, cols) view of an output array at `offset`."""
    n = rows * max(cols, 1)
    view = out[offset : offset + n]
    return view.reshape(rows, cols) if cols else view
