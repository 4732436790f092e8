"""Rauch-Tung-Striebel smoothing of the HypoSEA EKF, full and fixed-lag (thesis 6.2.6).

Backward pass, for k = n-1 .. 0 (F_{k+1} the prediction Jacobian into step k+1):

    C_k   = P_k|k F_{k+1}^T P_{k+1|k}^-1
    x_k|n = x_k|k + C_k (x_{k+1|n} - x_{k+1|k})
    P_k|n = P_k|k + C_k (P_{k+1|n} - P_{k+1|k}) C_k^T

FixedLagSmoother runs that pass over the last `lag` steps each time a step arrives and emits
the smoothed estimate `lag` steps back (p(x_{k-L} | z_1..k)), the online form the thesis asks
for "re-interpretation of recent history" (chapter 6 intro, item 6). A re-initialization
(F = NaN) is a boundary the pass does not cross.
"""

from __future__ import annotations

from collections import deque

import numpy as np
from numpy.typing import NDArray

from jimi_estimator.errors import check_range
from jimi_estimator.filters import StepRecord

FloatArray = NDArray[np.float64]


def rts_smooth(steps: list[StepRecord]) -> tuple[FloatArray, FloatArray]:
    """Smoothed states (n, ns) and covariances (n, ns, ns) of a whole record."""
    n = len(steps)
    xs = np.array([s.x_post for s in steps])
    Ps = np.array([s.P_post for s in steps])
    for k in range(n - 2, -1, -1):
        nxt = steps[k + 1]
        if not np.all(np.isfinite(nxt.F)):
            continue  # re-initialization boundary: keep the filtered estimate
        # C = P_post F^T P_prior^-1, solved in units scaled to unit variance (the states
        # span 1e-4 .. 1e2: unscaled, P_prior has a condition number ~1e12)
        s = np.sqrt(np.diag(nxt.P_prior))
        Pn = nxt.P_prior / np.outer(s, s)
        B = (steps[k].P_post @ nxt.F.T) / s
        C = np.linalg.solve(Pn, B.T).T / s
        xs[k] = steps[k].x_post + C @ (xs[k + 1] - nxt.x_prior)
        Ps[k] = steps[k].P_post + C @ (Ps[k + 1] - nxt.P_prior) @ C.T
        Ps[k] = 0.5 * (Ps[k] + Ps[k].T)
    return xs, Ps


class FixedLagSmoother:
    """Emit x_{k-L|k} for every new EKF step (after the first L)."""

    def __init__(self, lag: int = 20):
        """lag: number of steps [-] (at 1 kHz, milliseconds of look-ahead)."""
        self.lag = int(check_range('lag', lag, 1, 10000))
        self._window: deque[StepRecord] = deque(maxlen=self.lag + 1)

    def push(self, step: StepRecord) -> tuple[float, FloatArray, FloatArray] | None:
        """Add a step; returns (t, x, P) of the step `lag` back once the window is full."""
        self._window.append(step)
        if len(self._window) <= self.lag:
            return None
        xs, Ps = rts_smooth(list(self._window))
        return self._window[0].t, xs[0], Ps[0]
