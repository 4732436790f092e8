"""Compiled (numba) Kalman filter steps shared by the estimators' kernels.

The covariance prediction F P F^T, the symmetrization, the Joseph-form update with a diagonal
measurement noise and the definiteness check, written once for `hyposea_ekf` (6 states) and
`momentum_kernels` (8 states). Loops in a fixed summation order, so each kernel is the same
arithmetic as the numpy reference it is tested against (to round-off).
"""

from __future__ import annotations

import math

from numba import njit
import numpy as np


@njit(cache=True)
def matmul(A: np.ndarray, B: np.ndarray, out: np.ndarray) -> None:
    """Out = A B (out must not alias A or B)."""
    for r in range(A.shape[0]):
        for c in range(B.shape[1]):
            acc = 0.0
            for k in range(A.shape[1]):
                acc += A[r, k] * B[k, c]
            out[r, c] = acc


@njit(cache=True)
def matmul_bt(A: np.ndarray, B: np.ndarray, out: np.ndarray) -> None:
    """Out = A B^T (out must not alias A or B)."""
    for r in range(A.shape[0]):
        for c in range(B.shape[0]):
            acc = 0.0
            for k in range(A.shape[1]):
                acc += A[r, k] * B[c, k]
            out[r, c] = acc


@njit(cache=True)
def predict_covariance(F: np.ndarray, P: np.ndarray) -> None:
    """P = F P F^T in place (the caller adds the process noise)."""
    n = P.shape[0]
    FP = np.empty((n, n))
    matmul(F, P, FP)
    matmul_bt(FP, F, P)


@njit(cache=True)
def symmetrize(P: np.ndarray) -> None:
    """P = (P + P^T) / 2 in place (the diagonal is unchanged by it)."""
    n = P.shape[0]
    for r in range(n):
        for c in range(r + 1, n):
            s = 0.5 * (P[r, c] + P[c, r])
            P[r, c] = s
            P[c, r] = s


@njit(cache=True)
def joseph_update(
    x: np.ndarray, P: np.ndarray, H: np.ndarray, residual: np.ndarray, Rdiag: np.ndarray
) -> None:
    """Linear update with z - H x = residual, R = diag(Rdiag), Joseph form, then symmetrize.

    K = P H^T S^-1 with S = H P H^T + R; x += K residual;
    P = (I - K H) P (I - K H)^T + K R K^T.
    """
    n, m = P.shape[0], H.shape[0]
    PHT = np.empty((n, m))
    matmul_bt(P, H, PHT)
    S = np.empty((m, m))
    for r in range(m):
        for c in range(m):
            acc = 0.0
            for k in range(n):
                acc += H[r, k] * PHT[k, c]
            S[r, c] = acc + (Rdiag[r] if r == c else 0.0)
    K = np.linalg.solve(S, np.ascontiguousarray(PHT.T)).T  # S symmetric positive definite
    for r in range(n):
        acc = 0.0
        for k in range(m):
            acc += K[r, k] * residual[k]
        x[r] += acc
    IKH = np.empty((n, n))
    for r in range(n):
        for c in range(n):
            acc = 0.0
            for k in range(m):
                acc += K[r, k] * H[k, c]
            IKH[r, c] = (1.0 if r == c else 0.0) - acc
    T = np.empty((n, n))
    matmul(IKH, P, T)
    matmul_bt(T, IKH, P)
    for r in range(n):
        for c in range(n):
            krk = 0.0
            for k in range(m):
                krk += K[r, k] * Rdiag[k] * K[c, k]
            P[r, c] += krk
    symmetrize(P)


@njit(cache=True)
def positive_definite(P: np.ndarray) -> bool:
    """True when the Cholesky factorization of the symmetric P succeeds."""
    n = P.shape[0]
    L = np.zeros((n, n))
    for j in range(n):
        d = P[j, j]
        for k in range(j):
            d -= L[j, k] * L[j, k]
        if not d > 0.0:
            return False
        d = math.sqrt(d)
        L[j, j] = d
        for i in range(j + 1, n):
            acc = P[i, j]
            for k in range(j):
                acc -= L[i, k] * L[j, k]
            L[i, j] = acc / d
    return True
