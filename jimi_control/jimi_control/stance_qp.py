"""The stance problem as a small QP solved by OSQP (thesis 5.1-5.2, 5.10 done as constraints).

Variables x = [qdd (5), f (2), tau (2)]: joint accelerations [m/s^2, rad/s^2], the ground
reaction force on the foot f = (F_x, F_z) [N] in the world frame, joint torques [hip, knee] [N m].

    minimize    w_grf (F_z - F_zd)^2 + w_tc (tau_c(f) - tau_cd)^2
                + w_reg (|qdd|^2 + |tau|^2 + |f|^2) + w_rate |tau - tau_prev|^2
    subject to  M qdd - J^T f - S^T tau = -h          (dynamics; h = C v + g + joint friction)
                J qdd = -Jdot v                       (the foot does not move)
                0 <= F_z <= F_max                     (unilateral contact)
                |F_x| <= mu_ctrl F_z                  (friction cone, linear in the plane)
                |tau_i| <= tau_max                    (HypoSEA torque capability)

The optional w_rate term smooths the torques for series-elastic actuators whose torque cannot
jump (HypoSEA, thesis 4.6: limited torque bandwidth); it is off (0) for ideal actuators.
tau_c(f) = r_x F_z - r_z F_x with r = foot - CoM is the torque of f about the CoM (dL_c/dt).
The thesis solves (5.1) for one GRF and clamps F_x into the cone (5.10); the QP instead trades
the two tracking goals optimally inside the cone and the torque limits.

`build_qp` fills the matrices (fixed sparsity, so OSQP's factorization pattern is reused),
`solve_qp` updates OSQP (warm-started from the previous solution) and solves. `solve_snapshot`
is the 1 kHz path: the same QP's OSQP vectors filled by one compiled call (`_fill_values`)
instead of dense matrices (test_control_stance_qp.py holds the two equal), and OSQP's update
and solve called without the Python wrapper's per-call bookkeeping.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
import time
from typing import Any

from numba import njit
import numpy as np
from numpy.typing import NDArray
import osqp
import scipy.sparse as sp

from jimi_control.dynamics import SELECTION, Snapshot
from jimi_control.errors import QPError

FloatArray = NDArray[np.float64]

N_QDD, N_F, N_TAU = 5, 2, 2
N_X = N_QDD + N_F + N_TAU
I_F = slice(N_QDD, N_QDD + N_F)
I_TAU = slice(N_QDD + N_F, N_X)
N_CON = 5 + 2 + 1 + 2 + 2
F_MAX = 5000.0  # [N] generous upper bound of the vertical GRF (keeps the QP bounded)
INF = 1e30


def _pattern() -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """Structural non-zeros of P (upper triangle) and A; values may be zero at run time."""
    P = np.zeros((N_X, N_X), dtype=bool)
    P[np.arange(N_X), np.arange(N_X)] = True
    P[I_F, I_F] = np.triu(np.ones((N_F, N_F), dtype=bool))
    A = np.zeros((N_CON, N_X), dtype=bool)
    A[0:5, 0:5] = True  # M
    A[0:5, I_F] = True  # -J^T
    A[0:5, I_TAU] = SELECTION.T != 0  # -S^T
    A[5:7, 0:5] = True  # J
    A[7, N_QDD + 1] = True  # F_z
    A[8:10, I_F] = True  # +-F_x - mu F_z
    A[10:12, I_TAU] = np.eye(2, dtype=bool)
    return P, A


class _FixedPattern:
    """A CSC matrix with a fixed structure whose values are refreshed from dense arrays."""

    def __init__(self, pattern: NDArray[np.bool_]):
        self.csc = sp.csc_matrix(pattern.astype(float))
        self.csc.sort_indices()
        cols = np.repeat(np.arange(pattern.shape[1]), np.diff(self.csc.indptr))
        self.rows = self.csc.indices.copy()
        self.cols = cols
        if self.csc.nnz != int(pattern.sum()):
            raise QPError('internal: sparsity pattern lost entries')

    def values(self, dense: FloatArray) -> FloatArray:
        """The CSC data vector of `dense` in this pattern's order."""
        return np.ascontiguousarray(dense[self.rows, self.cols])

    def matrix(self, dense: FloatArray) -> sp.csc_matrix:
        """A CSC matrix with this pattern and the values of `dense`."""
        m = self.csc.copy()
        m.data = self.values(dense)
        return m


@dataclass
class StanceTargets:
    """What the stance controller asks of the QP."""

    grf_z: float  # desired vertical GRF F_zd [N] (5.8)
    com_torque: float  # desired torque about the CoM tau_cd [N m] (5.9)
    mu: float  # friction coefficient used by the controller [-]
    torque_limit: FloatArray  # |tau| limits [hip, knee] [N m]
    w_grf: float = 1.0
    w_com_torque: float = 2.0
    w_reg: float = 1e-5
    w_torque_rate: float = 0.0  # weight on |tau - tau_previous|^2 [1/(N m)^2] (SEA lag)
    tau_previous: FloatArray = field(default_factory=lambda: np.zeros(N_TAU))  # [N m]


@dataclass
class QPData:
    """A built QP: dense matrices (for inspection and tests) and the OSQP vectors."""

    P: FloatArray
    q: FloatArray
    A: FloatArray
    lower: FloatArray
    upper: FloatArray


@dataclass
class QPResult:
    """Result of one solve."""

    ok: bool  # solved (possibly inaccurate but within tolerance) and in time
    status: str  # 'solved', 'inaccurate', 'failed', 'late'
    qdd: FloatArray = field(default_factory=lambda: np.zeros(N_QDD))
    grf: FloatArray = field(default_factory=lambda: np.zeros(N_F))
    tau: FloatArray = field(default_factory=lambda: np.zeros(N_TAU))
    solve_time: float = 0.0  # wall time of setup/update + solve [s]
    iterations: int = 0


def build_qp(snap: Snapshot, targets: StanceTargets) -> QPData:
    """Fill the stance QP for one step (pure function of the snapshot and the targets)."""
    if not (np.isfinite(targets.grf_z) and np.isfinite(targets.com_torque)):
        raise QPError(
            f'non-finite QP target: grf_z = {targets.grf_z}, com_torque = {targets.com_torque}'
        )
    r = snap.leg
    a = np.array([-r[1], r[0]])  # tau_c = a . f
    e_z = np.array([0.0, 1.0])
    wg, wt, wr = targets.w_grf, targets.w_com_torque, targets.w_reg
    P = np.zeros((N_X, N_X))
    P[:N_QDD, :N_QDD] = 2.0 * wr * np.eye(N_QDD)
    P[I_TAU, I_TAU] = 2.0 * (wr + targets.w_torque_rate) * np.eye(N_TAU)
    P[I_F, I_F] = 2.0 * (wg * np.outer(e_z, e_z) + wt * np.outer(a, a) + wr * np.eye(N_F))
    qv = np.zeros(N_X)
    qv[I_F] = -2.0 * (wg * targets.grf_z * e_z + wt * targets.com_torque * a)
    qv[I_TAU] = -2.0 * targets.w_torque_rate * np.asarray(targets.tau_previous, dtype=float)

    mu = targets.mu
    A = np.zeros((N_CON, N_X))
    A[0:5, 0:5] = snap.M
    A[0:5, I_F] = -snap.J_foot.T
    A[0:5, I_TAU] = -SELECTION.T
    A[5:7, 0:5] = snap.J_foot
    A[7, N_QDD + 1] = 1.0
    A[8, I_F] = [1.0, -mu]
    A[9, I_F] = [-1.0, -mu]
    A[10:12, I_TAU] = np.eye(2)
    lim = np.asarray(targets.torque_limit, dtype=float)
    lower = np.concatenate([-snap.h, -snap.Jdot_v_foot, [0.0], [-INF, -INF], -lim])
    upper = np.concatenate([-snap.h, -snap.Jdot_v_foot, [F_MAX], [0.0, 0.0], lim])
    if not (np.all(np.isfinite(P)) and np.all(np.isfinite(A)) and np.all(np.isfinite(qv))):
        raise QPError('non-finite entry in the stance QP matrices')
    return QPData(P=P, q=qv, A=A, lower=lower, upper=upper)


@njit(cache=True)
def _fill_values(
    M: np.ndarray,
    J: np.ndarray,
    h: np.ndarray,
    jdv: np.ndarray,
    leg: np.ndarray,
    scalars: np.ndarray,
    tau_previous: np.ndarray,
    lim: np.ndarray,
    P_index: np.ndarray,
    A_index: np.ndarray,
    out_P: np.ndarray,
    out_q: np.ndarray,
    out_A: np.ndarray,
    out_l: np.ndarray,
    out_u: np.ndarray,
) -> bool:
    """`build_qp`'s OSQP vectors in the patterns' CSC order; False if any is non-finite.

    scalars = [grf_z, com_torque, mu, w_grf, w_com_torque, w_reg, w_torque_rate];
    P_index, A_index: (row, col) of each CSC entry (the `_FixedPattern` order).
    """
    fz, tc, mu, wg, wt, wr, wrate = (
        scalars[0], scalars[1], scalars[2], scalars[3], scalars[4], scalars[5], scalars[6]
    )  # fmt: skip
    a0, a1 = -leg[1], leg[0]  # tau_c = a . f
    P = np.zeros((N_X, N_X))
    for k in range(N_QDD):
        P[k, k] = 2.0 * wr
    for k in range(N_QDD + N_F, N_X):
        P[k, k] = 2.0 * (wr + wrate)
    f0 = N_QDD
    P[f0, f0] = 2.0 * (wt * a0 * a0 + wr)
    P[f0, f0 + 1] = 2.0 * (wt * a0 * a1)
    P[f0 + 1, f0 + 1] = 2.0 * (wg + wt * a1 * a1 + wr)
    A = np.zeros((N_CON, N_X))
    for r in range(N_QDD):
        for c in range(N_QDD):
            A[r, c] = M[r, c]
        A[r, f0] = -J[0, r]
        A[r, f0 + 1] = -J[1, r]
    A[3, N_QDD + N_F] = -1.0  # -S^T: hip torque drives the hip coordinate
    A[4, N_QDD + N_F + 1] = -1.0
    for r in range(2):
        for c in range(N_QDD):
            A[5 + r, c] = J[r, c]
    A[7, f0 + 1] = 1.0
    A[8, f0] = 1.0
    A[8, f0 + 1] = -mu
    A[9, f0] = -1.0
    A[9, f0 + 1] = -mu
    A[10, N_QDD + N_F] = 1.0
    A[11, N_QDD + N_F + 1] = 1.0
    finite = True
    for k in range(P_index.shape[0]):
        out_P[k] = P[P_index[k, 0], P_index[k, 1]]
        finite = finite and math.isfinite(out_P[k])
    for k in range(A_index.shape[0]):
        out_A[k] = A[A_index[k, 0], A_index[k, 1]]
        finite = finite and math.isfinite(out_A[k])
    for k in range(N_X):
        out_q[k] = 0.0
    out_q[f0] = -2.0 * (wt * tc * a0)
    out_q[f0 + 1] = -2.0 * (wg * fz + wt * tc * a1)
    out_q[N_QDD + N_F] = -2.0 * wrate * tau_previous[0]
    out_q[N_QDD + N_F + 1] = -2.0 * wrate * tau_previous[1]
    for k in range(N_X):
        finite = finite and math.isfinite(out_q[k])
    for k in range(N_QDD):
        out_l[k] = out_u[k] = -h[k]
    out_l[5] = out_u[5] = -jdv[0]
    out_l[6] = out_u[6] = -jdv[1]
    out_l[7], out_u[7] = 0.0, F_MAX
    out_l[8], out_u[8] = -INF, 0.0
    out_l[9], out_u[9] = -INF, 0.0
    out_l[10], out_u[10] = -lim[0], lim[0]
    out_l[11], out_u[11] = -lim[1], lim[1]
    return finite


class StanceQP:
    """OSQP workspace for the stance QP; set up once, then updated and warm-started."""

    def __init__(self, time_limit: float = 8e-4):
        """time_limit [s]: a solve longer than this counts as late (result not used)."""
        self.time_limit = time_limit
        P_pat, A_pat = _pattern()
        self._P = _FixedPattern(P_pat)
        self._A = _FixedPattern(A_pat)
        self._P_index = np.stack([self._P.rows, self._P.cols], axis=1).astype(np.int64)
        self._A_index = np.stack([self._A.rows, self._A.cols], axis=1).astype(np.int64)
        self._Px = np.empty(len(self._P.rows))
        self._Ax = np.empty(len(self._A.rows))
        self._qv = np.empty(N_X)
        self._lower = np.empty(N_CON)
        self._upper = np.empty(N_CON)
        self._scalars = np.empty(7)
        self._solver: osqp.OSQP | None = None
        self._core: Any = None  # the solver's compiled object (see _setup)

    def _setup(self, Px: FloatArray, qv: FloatArray, Ax: FloatArray, lower, upper) -> None:
        P = self._P.csc.copy()
        P.data = np.array(Px, dtype=float)
        A = self._A.csc.copy()
        A.data = np.array(Ax, dtype=float)
        solver = osqp.OSQP()
        solver.setup(
            P,
            qv,
            A,
            lower,
            upper,
            verbose=False,
            warm_starting=True,
            polishing=True,
            eps_abs=1e-5,
            eps_rel=1e-5,
            max_iter=400,
            adaptive_rho=True,
            check_termination=5,
        )
        self._solver = solver
        # osqp.OSQP.update and .solve wrap the compiled solver with per-call bookkeeping
        # (bound clipping, a derivative cache, an info namespace): ~40 us a solve here. The
        # 1 kHz path calls the compiled object directly (osqp pinned in requirements/); the
        # bounds are within OSQP_INFTY already.
        self._core = getattr(solver, '_solver', None)

    def solve_qp(self, qp: QPData) -> QPResult:
        """Solve one built QP; failures and late solves are reported in the result, not raised."""
        return self._solve(
            self._P.values(np.triu(qp.P)),
            qp.q,
            self._A.values(qp.A),
            np.maximum(qp.lower, -INF),
            np.minimum(qp.upper, INF),
        )

    def solve_snapshot(self, snap: Snapshot, targets: StanceTargets) -> QPResult:
        """`solve_qp(build_qp(snap, targets))`, with the vectors filled by one compiled call."""
        if not (math.isfinite(targets.grf_z) and math.isfinite(targets.com_torque)):
            raise QPError(
                f'non-finite QP target: grf_z = {targets.grf_z}, com_torque = {targets.com_torque}'
            )
        sc = self._scalars
        sc[0], sc[1], sc[2], sc[3] = targets.grf_z, targets.com_torque, targets.mu, targets.w_grf
        sc[4], sc[5], sc[6] = targets.w_com_torque, targets.w_reg, targets.w_torque_rate
        finite = _fill_values(
            snap.M, snap.J_foot, snap.h, snap.Jdot_v_foot, snap.foot - snap.com, sc,
            np.asarray(targets.tau_previous, dtype=float),
            np.asarray(targets.torque_limit, dtype=float),
            self._P_index, self._A_index, self._Px, self._qv, self._Ax, self._lower, self._upper,
        )  # fmt: skip
        if not finite:
            raise QPError('non-finite entry in the stance QP matrices')
        return self._solve(self._Px, self._qv, self._Ax, self._lower, self._upper)

    def _solve(
        self, Px: FloatArray, qv: FloatArray, Ax: FloatArray, lower: FloatArray, upper: FloatArray
    ) -> QPResult:
        start = time.perf_counter()
        fresh = self._solver is None
        if self._solver is None:
            self._setup(Px, qv, Ax, lower, upper)  # one-off factorization: no time limit
        elif self._core is not None:
            self._core.update_data_vec(q=qv, l=lower, u=upper)
            self._core.update_data_mat(P_x=Px, P_i=None, A_x=Ax, A_i=None)
        else:
            self._solver.update(q=qv, l=lower, u=upper, Px=Px, Ax=Ax)
        assert self._solver is not None
        if self._core is not None:
            self._core.solve()
            status_val = int(self._core.info.status_val)
            iterations = int(self._core.info.iter)
            solution = self._core.solution.x
        else:
            res = self._solver.solve(raise_error=False)
            status_val, iterations, solution = int(res.info.status_val), int(res.info.iter), res.x
        elapsed = time.perf_counter() - start
        x = np.array(solution, dtype=float) if solution is not None else np.full(N_X, np.nan)
        if status_val == osqp.SolverStatus.OSQP_SOLVED:
            status = 'solved'
        elif status_val == osqp.SolverStatus.OSQP_SOLVED_INACCURATE:
            status = 'inaccurate'
        else:
            status = 'failed'
        if status != 'failed' and not np.all(np.isfinite(x)):
            status = 'failed'
        if status != 'failed' and elapsed > self.time_limit and not fresh:
            status = 'late'
        ok = status in ('solved', 'inaccurate')
        if status == 'failed':
            # A failed solve must not poison the next warm start.
            self._solver.warm_start(x=np.zeros(N_X), y=np.zeros(N_CON))
        return QPResult(
            ok=ok,
            status=status,
            qdd=x[:N_QDD].copy(),
            grf=x[I_F].copy(),
            tau=x[I_TAU].copy(),
            solve_time=elapsed,
            iterations=iterations,
        )


def analytic_stance_torques(
    snap: Snapshot, grf: FloatArray, torque_limit: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """The thesis' direct solve (5.1) for a given GRF: (tau, qdd), tau clipped to the limits.

    The KKT system [M -S^T; J 0] [qdd; tau] = [J^T f - h; -Jdot v] is square (5 + 2 unknowns
    and equations); it is solved by least squares so a singular leg yields finite torques.
    """
    K = np.zeros((7, 7))
    K[:5, :5] = snap.M
    K[:5, 5:] = -SELECTION.T
    K[5:, :5] = snap.J_foot
    rhs = np.concatenate([snap.J_foot.T @ grf - snap.h, -snap.Jdot_v_foot])
    sol, *_ = np.linalg.lstsq(K, rhs, rcond=1e-9)
    tau = np.clip(sol[5:], -torque_limit, torque_limit)
    return tau, sol[:5]
