"""Online recursive weighted least squares with forgetting (thesis 6.2.4, 6.7).

RecursiveWLS is the generic estimator (a Kalman filter on constant-plus-drift parameters, as
6.7 puts it). ElectricalTracker applies it to the electrical power balance of the filter's
estimates,

    v_a i_m - L_m i_m di_m/dt = R_m i_m^2 + K_T i_m thetadot_r        [W]

so the stator resistance (which rises with winding temperature, Table 6.1: 2.5-4 ohm) and the
torque constant are tracked; the tracked R_m is fed back to the filter (track_resistance, as
hyposea_estimator does).
CompiledElectricalTracker is the same tracker as one compiled (numba) call per sample, for the
1 kHz node (test_estimator_online_id.py holds the two equal).
"""

from __future__ import annotations

import math
from typing import Any

from numba import njit
import numpy as np
from numpy.typing import ArrayLike, NDArray

from jimi_estimator.errors import EstimatorParameterError, MeasurementError, check_range
from jimi_estimator.finite_diff import BackwardDifferentiator
from jimi_estimator.phs import with_parameters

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

    def std_of(self, k: int) -> float:
        """std[k] alone [unit of theta[k]]."""
        return math.sqrt(max(float(self.P[k, k]), 0.0))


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
        if not (math.isfinite(y) and math.isfinite(i_m * w_r)):
            return None  # a NaN voltage or speed carries no evidence (and would stick)
        return self.rls.update([i_m * i_m, i_m * w_r], y, self.weight)

    def reset_derivative(self) -> None:
        """After a gap the current derivative must restart."""
        self._di.reset()


# CompiledElectricalTracker's state array
S_T, S_I = 0, 3  # the last 3 stamps [s] and currents [A] (oldest first)
S_COUNT, S_THETA, S_P, S_UPDATES = 6, 7, 9, 13  # samples held, [R_m, K_T], P (2x2), updates
S_L, S_MIN_CURRENT, S_WEIGHT, S_FORGETTING = 14, 15, 16, 17
N_STATE = 18


@njit(cache=True)
def _tracker_update(s: np.ndarray, t: float, v_a: float, i_m: float, w_r: float) -> int:
    """ElectricalTracker.update on the state array.

    Returns 1 after an update, 0 if none, -1 if t is not after the last stamp.
    """
    count = int(s[S_COUNT])
    if count > 0 and t <= s[S_T + 2]:
        return -1
    for k in range(2):
        s[S_T + k] = s[S_T + k + 1]
        s[S_I + k] = s[S_I + k + 1]
    s[S_T + 2] = t
    s[S_I + 2] = i_m
    s[S_COUNT] = min(count + 1, 3)
    if count + 1 < 3 or abs(i_m) < s[S_MIN_CURRENT]:
        return 0
    # backward first derivative on the 3 (irregular) stamps: the Lagrange weights at t
    a = s[S_T] - t
    b = s[S_T + 1] - t
    di = -b / ((a - b) * a) * s[S_I] - a / ((b - a) * b) * s[S_I + 1] - (a + b) / (a * b) * i_m
    y = v_a * i_m - s[S_L] * i_m * di
    phi0, phi1 = i_m * i_m, i_m * w_r
    if not (math.isfinite(y) and math.isfinite(phi1)):
        return 0  # a NaN voltage or speed (or a derivative over stamps ~0 apart): no evidence
    P00, P01, P10, P11 = s[S_P], s[S_P + 1], s[S_P + 2], s[S_P + 3]
    q0 = P00 * phi0 + P01 * phi1
    q1 = P10 * phi0 + P11 * phi1
    lam = s[S_FORGETTING]
    denom = lam / s[S_WEIGHT] + (phi0 * q0 + phi1 * q1)
    g0, g1 = q0 / denom, q1 / denom
    err = y - (phi0 * s[S_THETA] + phi1 * s[S_THETA + 1])
    s[S_THETA] += g0 * err
    s[S_THETA + 1] += g1 * err
    n00 = (P00 - g0 * q0) / lam
    n01 = (P01 - g0 * q1) / lam
    n10 = (P10 - g1 * q0) / lam
    n11 = (P11 - g1 * q1) / lam
    s[S_P] = 0.5 * (n00 + n00)
    s[S_P + 1] = s[S_P + 2] = 0.5 * (n01 + n10)
    s[S_P + 3] = 0.5 * (n11 + n11)
    s[S_UPDATES] += 1.0
    return 1


class _CompiledRls:
    """The RecursiveWLS view of a CompiledElectricalTracker (theta, P, updates, std)."""

    def __init__(self, state: FloatArray):
        self._s = state

    @property
    def theta(self) -> FloatArray:
        return self._s[S_THETA : S_THETA + 2].copy()

    @property
    def P(self) -> FloatArray:  # noqa: N802 (RecursiveWLS.P)
        return self._s[S_P : S_P + 4].reshape(2, 2).copy()

    @property
    def updates(self) -> int:
        return int(self._s[S_UPDATES])

    @property
    def std(self) -> FloatArray:
        return np.sqrt(np.maximum(np.diag(self.P), 0.0))

    def std_of(self, k: int) -> float:
        """std[k] without building the arrays (1 kHz)."""
        return math.sqrt(max(float(self._s[S_P + 3 * k]), 0.0))


class CompiledElectricalTracker:
    """ElectricalTracker with its per-sample work in one compiled call (same arguments)."""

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
        """As ElectricalTracker (which validates the arguments)."""
        ref = ElectricalTracker(R_m, K_T, L_m, time_constant, rate, min_current, power_std)
        s = np.zeros(N_STATE)
        s[S_THETA : S_THETA + 2] = ref.rls.theta
        s[S_P : S_P + 4] = ref.rls.P.ravel()
        s[S_L], s[S_MIN_CURRENT] = L_m, ref.min_current
        s[S_WEIGHT], s[S_FORGETTING] = ref.weight, ref.rls.forgetting
        self._s = s
        self.rls = _CompiledRls(s)

    def update(self, t: float, v_a: float, i_m: float, w_r: float) -> FloatArray | None:
        """Feed one sample; returns [R_m, K_T] after an informative update, else None."""
        code = _tracker_update(self._s, t, v_a, i_m, w_r)
        if code < 0:
            raise MeasurementError(f'stamp {t!r} does not follow {self._s[S_T + 2]!r}') from None
        return self.rls.theta if code else None

    def reset_derivative(self) -> None:
        """After a gap the current derivative must restart."""
        self._s[S_COUNT] = 0.0


FEED_EVERY = 100  # tracker updates between two R_m fed to the filter


def tracker_base(f: Any) -> float:
    """The configured (not tracked) R_m of a filter [ohm], the centre of the clamp.

    (base_params follows every R_m fed: a clamp around it would let R_m drift without bound.)
    """
    return float(f.configured_params.R_m)


def track_resistance(
    tracker: ElectricalTracker | CompiledElectricalTracker,
    f: Any,
    t: float,
    v_a: float,
    i_m: float,
    w_r: float,
) -> None:
    """Feed the tracker one sample of the filter f's estimates (as its update).

    Every FEED_EVERY-th update sets f's R_m to the tracked one, clamped to 0.5-2 times the
    configured value (a HypoSeaFilter or CompiledHypoSeaEkf: set_params, configured_params).
    """
    theta = tracker.update(t, v_a, i_m, w_r)
    if theta is not None and tracker.rls.updates % FEED_EVERY == 0:
        r_m = min(max(float(theta[0]), 0.5 * tracker_base(f)), 2.0 * tracker_base(f))
        f.set_params(with_parameters(f.base_params, {'R_m': r_m}))
