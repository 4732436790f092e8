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
from jimi_estimator.phs import HypoSeaModel, PowerFlows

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


def trajectory_power_flows(
    model: HypoSeaModel, t: FloatArray, states: FloatArray, voltage: FloatArray
) -> PowerFlows:
    """Power flows [W] along an estimated trajectory (offline), one per sample interval.

    Interval k is [t_k, t_k+1); voltage[k] is the v_a applied over it (PWM hold). As in the
    online filter: the voltage times the trapezoid of the current, trapezoids of the
    dissipations and of tau_ext thetadot_j, energy differences for the storages.
    states: (n, 6) filter states [Phi_m, h_r, h_j, theta_e, theta_r, tau_ext].
    """
    x = np.asarray(states, dtype=float)
    t = np.asarray(t, dtype=float)
    p = model.p
    psi = model.efforts(x[:, :4])
    energies = model.energies(x[:, :4])
    dt = np.diff(t)
    i, w_r, w_j = psi[:, 0], psi[:, 1], psi[:, 2]
    w_e = w_r / p.G_er - p.G_je * w_j

    def trap(a: FloatArray) -> FloatArray:
        return 0.5 * (a[1:] + a[:-1])

    rate = np.diff(energies, axis=0) / dt[:, None]
    return PowerFlows(
        electrical=np.asarray(voltage, dtype=float)[:-1] * trap(i),
        resistance=p.R_m * trap(i * i),
        inductance=rate[:, 0],
        electromechanical=p.K_T * trap(i * w_r),
        rotor_kinetic=rate[:, 1],
        rotor_friction=p.b_r * trap(w_r * w_r),
        spring=rate[:, 3],
        differential_friction=p.b_e * trap(w_e * w_e),
        joint_kinetic=rate[:, 2],
        joint_friction=p.b_j * trap(w_j * w_j),
        external=trap(x[:, 5] * w_j),
    )
