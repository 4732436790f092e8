"""Online recursive weighted least squares with forgetting (thesis 6.2.4, 6.7).

RecursiveWLS is the generic estimator (a Kalman filter on constant-plus-drift parameters, as
6.7 puts it). ElectricalTracker applies it to the electrical power balance of the filter's
estimates,

    v_a i_m - L_m i_m di_m/dt = R_m i_m^2 + K_T i_m thetadot_r        [W]

so the stator resistance (which rises with winding temperature, Table 6.1: 2.5-4 ohm) and the
torque constant are tracked; the tracked R_m is fed back to the filter (hyposea_estimator).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from jimi_estimator.errors import EstimatorParameterError, check_range
from jimi_estimator.finite_diff import BackwardDifferentiator

FloatArray = NDArray[np.float64]


class RecursiveWLS:
    """theta minimizing sum_k lambda^(n-k) w_k (y_k - phi_k . theta)^2 (exponential forgetting)."""

    def __init__(self, theta0: ArrayLike, p0: ArrayLike, forgetting: float):
        """theta0: initial estimate; p0: its covariance (diagonal values); forgetting in (0, 1]."""
        self.theta = np.asarray(theta0, dtype=float).copy()
        self.P = np.diag(np.asarray(p0, dtype=float))
        self.forgetting = check_range('forgetting', forgetting, 1e-6, 1.0)
        if self.forgetting <= 0.0:
            raise EstimatorParameterError(f'forgetting = {forgetting}: allowed (0, 1]')
        self.updates = 0

    def update(self, phi: ArrayLike, y: float, weight: float = 1.0) -> FloatArray:
        """One measurement y = phi . theta + e with var(e) = 1 / weight; returns theta."""
        phi = np.asarray(phi, dtype=float)
        Pphi = self.P @ phi
        gain = Pphi / (self.forgetting / weight + phi @ Pphi)
        self.theta = self.theta + gain * (y - phi @ self.theta)
        self.P = (self.P - np.outer(gain, Pphi)) / self.forgetting
        self.P = 0.5 * (self.P + self.P.T)
        self.updates += 1
        return self.theta

    @property
    def std(self) -> FloatArray:
        """Standard deviations of theta (from P; meaningful when weights are 1/variances)."""
        return np.sqrt(np.maximum(np.diag(self.P), 0.0))


class ElectricalTracker:
    """Track [R_m, K_T] from (t, v_a, i_m, thetadot_r) of the filter's estimates."""

    def __init__(
        self,
        R_m: float,
        K_T: float,
        L_m: float,
        time_constant: float = 10.0,
        rate: float = 1000.0,
        min_current: float = 0.5,
        power_std: float = 2.0,
    ):
        """Tracker with prior R_m [ohm], K_T [N m/A] and the known L_m [H].

        time_constant [s] of the forgetting at `rate` [Hz] updates; min_current [A] below
        which a sample carries no information about R_m; power_std [W] the residual scale.
        """
        check_range('time_constant', time_constant, 0.01, 1e6)
        check_range('rate', rate, 1.0, 1e5)
        self.min_current = check_range('min_current', min_current, 0.0, 100.0)
        self.weight = 1.0 / check_range('power_std', power_std, 1e-6, 1e6) ** 2
        self.L_m = L_m
        self.rls = RecursiveWLS([R_m, K_T], [R_m**2, K_T**2], 1.0 - 1.0 / (time_constant * rate))
        self._di = BackwardDifferentiator(1, 2)

    def update(self, t: float, v_a: float, i_m: float, w_r: float) -> FloatArray | None:
        """Feed one sample; returns [R_m, K_T] after an informative update, else None."""
        di = self._di.push(t, i_m)
        if di is None or abs(i_m) < self.min_current:
            return None
        y = v_a * i_m - self.L_m * i_m * float(di)
        return self.rls.update([i_m * i_m, i_m * w_r], y, self.weight)

    def reset_derivative(self) -> None:
        """After a gap the current derivative must restart."""
        self._di.reset()
