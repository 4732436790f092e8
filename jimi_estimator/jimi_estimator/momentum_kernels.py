"""Compiled (numba) steps of the robot state estimator's momentum EKF (momentum_ekf.py).

The equations are those of `momentum_ekf.MomentumEkf`, `RobotStateEstimator._step` and
`StateKinematics.contact_force`, in the same order; the rigid-body quantities come from
jimi_description.planar instead of Pinocchio. `RobotStateEstimator` runs these when its
config says backend 'compiled' (default) and the numpy/Pinocchio code when 'pinocchio' (the
reference; test_estimator_robot_state_compiled.py holds the two equal on a recorded run).

State x = [x_h, z_h, theta_b, p_x, p_z, L_y, f_x, f_z] (m, m, rad, kg m/s, kg m/s,
kg m^2/s, N, N), P its 8x8 covariance.
"""

from __future__ import annotations

import math

from numba import njit
import numpy as np

from jimi_description import planar
from jimi_estimator import kalman_kernels as kk

NX = 8

# kinematics(): outputs
K_VB, K_FOOT, K_COM, K_FOOT_VZ, K_GRF = 0, 3, 5, 7, 8  # vb (3), foot (2), com (2), v_z, f (2)
N_K = 10
# noise array of predict()
N_POSE, N_MOMENTUM, N_GRF, N_EXTERNAL = range(4)


@njit(cache=True)
def _inv3(A: np.ndarray, out: np.ndarray) -> None:
    """Inverse of a 3x3 matrix (the base block of the centroidal map)."""
    out[:, :] = np.linalg.inv(np.ascontiguousarray(A))


@njit(cache=True)
def kinematics(
    q: np.ndarray,
    vj: np.ndarray,
    h: np.ndarray,
    efforts: np.ndarray,
    has_efforts: bool,
    stance: bool,
    contact_height: float,
    P: np.ndarray,
    out_planar: np.ndarray,
    Ab_inv: np.ndarray,
    out: np.ndarray,
) -> None:
    """_step's kinematics: centroidal map, base velocity from h, foot, contact force.

    q: configuration (base from the filter, joints measured); vj: joint rates; h: momentum
    (p_x, p_z, L_y); efforts: measured joint torques [hip, knee] (has_efforts False: none).
    Fills out_planar (planar.evaluate at (q, v), v with the base velocity), Ab_inv and out.
    """
    zero = np.zeros(5)
    planar.evaluate(q, zero, P, out_planar)  # A_g depends on q only
    A_g = out_planar[planar.O_A_G : planar.O_A_G + 15].reshape((3, 5))
    _inv3(A_g[:, :3], Ab_inv)
    rhs = np.empty(3)
    for r in range(3):
        rhs[r] = h[r] - (A_g[r, 3] * vj[0] + A_g[r, 4] * vj[1])
    v = np.empty(5)
    for r in range(3):
        v[r] = Ab_inv[r, 0] * rhs[0] + Ab_inv[r, 1] * rhs[1] + Ab_inv[r, 2] * rhs[2]
        out[K_VB + r] = v[r]
    v[3], v[4] = vj[0], vj[1]
    planar.evaluate(q, v, P, out_planar)  # velocities and the bias forces at (q, v)
    J = out_planar[planar.O_J_FOOT : planar.O_J_FOOT + 10].reshape((2, 5))
    out[K_FOOT] = out_planar[planar.O_FOOT]
    out[K_FOOT + 1] = out_planar[planar.O_FOOT + 1]
    out[K_COM] = out_planar[planar.O_COM]
    out[K_COM + 1] = out_planar[planar.O_COM + 1]
    vz = 0.0
    for a in range(3):
        vz += J[1, a] * v[a]
    out[K_FOOT_VZ] = vz + (J[1, 3] * vj[0] + J[1, 4] * vj[1])
    near = stance or out[K_FOOT + 1] <= contact_height
    if not has_efforts:
        out[K_GRF] = out[K_GRF + 1] = math.nan
    elif not near:
        out[K_GRF] = out[K_GRF + 1] = 0.0
    else:
        contact_force(out_planar, efforts, out[K_GRF : K_GRF + 2])


@njit(cache=True)
def contact_force(out_planar: np.ndarray, efforts: np.ndarray, f: np.ndarray) -> None:
    """Ground force (x, z) [N] keeping the foot fixed (StateKinematics.contact_force, 3.34).

    f = -(J M^-1 J^T)^-1 (J M^-1 (S^T tau - b) + Jdot v), b = nonlinear effects.
    """
    M = np.ascontiguousarray(out_planar[planar.O_M : planar.O_M + 25].reshape((5, 5)))
    b = out_planar[planar.O_NLE : planar.O_NLE + 5]
    J = np.ascontiguousarray(out_planar[planar.O_J_FOOT : planar.O_J_FOOT + 10].reshape((2, 5)))
    drift = out_planar[planar.O_JDV_FOOT : planar.O_JDV_FOOT + 2]
    rhs_tau = np.empty(5)
    for k in range(5):
        rhs_tau[k] = -b[k]
    rhs_tau[3] += efforts[0]
    rhs_tau[4] += efforts[1]
    Minv_Jt = np.linalg.solve(M, np.ascontiguousarray(J.T))
    Minv_r = np.linalg.solve(M, rhs_tau)
    A = np.empty((2, 2))
    rhs = np.empty(2)
    for r in range(2):
        acc = 0.0
        for k in range(5):
            acc += J[r, k] * Minv_r[k]
        rhs[r] = acc + drift[r]
        for c in range(2):
            acc = 0.0
            for k in range(5):
                acc += J[r, k] * Minv_Jt[k, c]
            A[r, c] = acc
    sol = np.linalg.solve(A, rhs)
    f[0] = -sol[0]
    f[1] = -sol[1]


@njit(cache=True)
def predict(
    x: np.ndarray,
    P: np.ndarray,
    dt: float,
    vb: np.ndarray,
    gravity_force: float,
    dvb_dh: np.ndarray,
    stance: bool,
    foot_r: np.ndarray,
    noise: np.ndarray,
) -> None:
    """MomentumEkf.predict without its bookkeeping (displacement, history)."""
    for k in range(3):
        x[k] += dt * vb[k]
    x[3] += dt * x[6]
    x[4] += dt * x[7]
    x[4] -= dt * gravity_force
    F = np.eye(NX)
    for r in range(3):
        for c in range(3):
            F[r, 3 + c] = dt * dvb_dh[r, c]
    F[3, 6] = dt
    F[4, 7] = dt
    Q = np.zeros((NX, NX))
    for k in range(3):
        Q[k, k] = noise[N_POSE] ** 2 * dt
        Q[3 + k, 3 + k] = noise[N_MOMENTUM] ** 2 * dt
    if stance:
        rx, rz = foot_r[0], foot_r[1]
        G = np.array([[1.0, 0.0], [0.0, 1.0], [rz, -rx]])
        for r in range(3):
            for c in range(3):
                Q[3 + r, 3 + c] += (G[r, 0] * G[c, 0] + G[r, 1] * G[c, 1]) * noise[N_GRF] ** 2 * dt
    else:
        Q[6, 6] = Q[7, 7] = noise[N_EXTERNAL] ** 2 * dt
    kk.predict_covariance(F, P)
    for r in range(NX):
        for c in range(NX):
            P[r, c] += Q[r, c]


@njit(cache=True)
def update(x: np.ndarray, P: np.ndarray, H: np.ndarray, residual: np.ndarray, Rdiag: np.ndarray):
    """MomentumEkf.update: Joseph-form update with a diagonal R, then symmetrization."""
    kk.joseph_update(x, P, H, residual, Rdiag)


@njit(cache=True)
def stance_update(
    x: np.ndarray,
    P: np.ndarray,
    J: np.ndarray,
    Ab_inv: np.ndarray,
    A_g: np.ndarray,
    vj: np.ndarray,
    foot_speed_var: float,
) -> None:
    """Rigid no-slip contact (3.34): the foot's zero velocity as a measurement of h."""
    Hh = np.empty((2, 3))
    for r in range(2):
        for c in range(3):
            Hh[r, c] = J[r, 0] * Ab_inv[0, c] + J[r, 1] * Ab_inv[1, c] + J[r, 2] * Ab_inv[2, c]
    d = np.empty(3)
    for r in range(3):
        d[r] = x[3 + r] - (A_g[r, 3] * vj[0] + A_g[r, 4] * vj[1])
    residual = np.empty(2)
    for r in range(2):
        fv = Hh[r, 0] * d[0] + Hh[r, 1] * d[1] + Hh[r, 2] * d[2]
        residual[r] = -(fv + (J[r, 3] * vj[0] + J[r, 4] * vj[1]))
    H = np.zeros((2, NX))
    for r in range(2):
        for c in range(3):
            H[r, 3 + c] = Hh[r, c]
    update(x, P, H, residual, np.array([foot_speed_var, foot_speed_var]))


@njit(cache=True)
def base_velocity(A_g: np.ndarray, h: np.ndarray, vj: np.ndarray, out: np.ndarray) -> None:
    """Base velocity the momentum and joint rates imply: A_b^-1 (h - A_j vj)."""
    rhs = np.empty(3)
    for r in range(3):
        rhs[r] = h[r] - (A_g[r, 3] * vj[0] + A_g[r, 4] * vj[1])
    out[:] = np.linalg.solve(np.ascontiguousarray(A_g[:, :3]), rhs)
