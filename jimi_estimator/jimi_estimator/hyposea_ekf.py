"""The HypoSEA EKF of `filters.py`, compiled (numba): the same filter at a fraction of the CPU.

`filters.HypoSeaFilter` (filterpy, numpy) is the reference: every equation here is the one
written there, in the same order, on the same 6-state model (see that module's docstring):
RK4 prediction in sub-steps with the series-expanded state transition, the Joseph-form linear
update of z = [i_m, theta_r, theta_e] (+ thetadot_r when reported), symmetrization and the
positive-definiteness check, then the outputs (efforts, variances, joint torque, interval power
flows). `test_estimator_hyposea_ekf.py` holds the two equal (1e-9 relative) on recorded
actuator data. At 1 kHz per actuator the reference spends ~200 us a step in small-array
overhead; `CompiledHypoSeaEkf.step_values` one compiled call.

Rare paths stay in Python and are the reference's own code: (re)initialization after a gap,
and the eigenvalue repair of a covariance that lost definiteness.
"""

from __future__ import annotations

import math

from numba import njit
import numpy as np
from numpy.typing import NDArray

from jimi_description.params import HypoSeaParams
from jimi_estimator import kalman_kernels as kk
from jimi_estimator.filters import (
    NS,
    Counters,
    Estimate,
    FilterConfig,
    HypoSeaFilter,
    Measurement,
)
from jimi_estimator.phs import PowerFlows

FloatArray = NDArray[np.float64]

# ---- constants array C -------------------------------------------------------------------
C_LM, C_IR, C_IJ, C_KR2, C_KR, C_LP, C_GER, C_GJE, C_BE = range(9)
C_RM, C_KT, C_BR, C_BJ, C_KE, C_MAX_SUBSTEP, C_W_VAR = range(9, 16)
N_C = 16

# ---- outputs (layout of `step_values`' array) ----------------------------------------------
O_X, O_P, O_PSI, O_PSI_VAR = 0, 4, 20, 24  # x (4), P (4x4), psi (4), psi variances (4)
O_THETA_R, O_TAU_EXT, O_TAU_EXT_VAR, O_JOINT_TORQUE, O_JOINT_TORQUE_VAR = range(28, 33)
O_POWER = 33  # the 11 PowerFlows fields in declaration order [W]
O_UNMODELLED, O_ENERGY_UNMODELLED, O_HAS_POWER = 44, 45, 46
N_OUT = 47
POWER_FIELDS = (
    'electrical', 'resistance', 'inductance', 'electromechanical', 'rotor_kinetic',
    'rotor_friction', 'spring', 'differential_friction', 'joint_kinetic', 'joint_friction',
    'external',
)  # fmt: skip
N_PREV = 10  # the previous sample of the interval power flows: t, i, w_r, w_j, w_e, tau_ext, 4 E

# step_values' return codes
OK, NEEDS_REPAIR = 0, 1


@njit(cache=True)
def _f(x, v, A6, col, C, out):
    """State derivative of the 6-state model (filters.HypoSeaFilter._f)."""
    th = x[3]
    tau_ee = C[C_KR2] * math.sin(th) * (C[C_KR] * (1.0 - math.cos(th)) + C[C_LP])
    for r in range(NS):
        acc = 0.0
        for c in range(NS):
            acc += A6[r, c] * x[c]
        out[r] = acc + col[r] * tau_ee
    out[0] += v


@njit(cache=True)
def _jac(x, A6, col, C, J):
    """Jacobian of _f (filters.HypoSeaFilter._jac): A6 plus the spring stiffness column (4.10)."""
    th = x[3]
    sin_t = math.sin(th)
    kr2, kr, lp = C[C_KR2], C[C_KR], C[C_LP]
    Kt = 2.0 * kr2 * kr * sin_t * sin_t + (kr2 * kr + kr2 * lp) * math.cos(th) - kr2 * kr
    for r in range(NS):
        for c in range(NS):
            J[r, c] = A6[r, c]
        J[r, 3] += col[r] * Kt


@njit(cache=True)
def _propagate(x, v_start, v_end, dt, A6, col, C, F):
    """RK4 over dt in sub-steps <= max_substep; F = d x'/d x (filters.propagate)."""
    n = max(1, math.ceil(dt / C[C_MAX_SUBSTEP] - 1e-9))
    h = dt / n
    J = np.empty((NS, NS))
    Jh2 = np.empty((NS, NS))
    T = np.empty((NS, NS))
    step = np.empty((NS, NS))
    prod = np.empty((NS, NS))
    k1, k2, k3, k4 = np.empty(NS), np.empty(NS), np.empty(NS), np.empty(NS)
    tmp = np.empty(NS)
    for r in range(NS):
        for c in range(NS):
            F[r, c] = 1.0 if r == c else 0.0
    for j in range(n):
        v = v_start if j == 0 else v_start + (v_end - v_start) * j / n
        _jac(x, A6, col, C, J)
        for r in range(NS):
            for c in range(NS):
                J[r, c] *= h
        kk.matmul(J, J, Jh2)
        for r in range(NS):
            for c in range(NS):
                T[r, c] = (0.5 if r == c else 0.0) + J[r, c] / 6.0 + Jh2[r, c] / 24.0
        kk.matmul(Jh2, T, prod)
        for r in range(NS):
            for c in range(NS):
                step[r, c] = (1.0 if r == c else 0.0) + J[r, c] + prod[r, c]
        if n == 1:
            for r in range(NS):
                for c in range(NS):
                    F[r, c] = step[r, c]
        else:
            kk.matmul(step, F, prod)
            for r in range(NS):
                for c in range(NS):
                    F[r, c] = prod[r, c]
        _f(x, v, A6, col, C, k1)
        for r in range(NS):
            tmp[r] = x[r] + 0.5 * h * k1[r]
        _f(tmp, v, A6, col, C, k2)
        for r in range(NS):
            tmp[r] = x[r] + 0.5 * h * k2[r]
        _f(tmp, v, A6, col, C, k3)
        for r in range(NS):
            tmp[r] = x[r] + h * k3[r]
        _f(tmp, v, A6, col, C, k4)
        for r in range(NS):
            x[r] = x[r] + h / 6.0 * (k1[r] + 2.0 * k2[r] + 2.0 * k3[r] + k4[r])


@njit(cache=True)
def _predict_update(x, P, z, nz, Rdiag, Qc, v_start, v_end, dt, A6, col, C):
    """Prediction, symmetrization, Joseph update (filters._predict_update, EKF branch).

    Returns True when the updated P is positive definite (else the caller repairs it).
    """
    F = np.empty((NS, NS))
    _propagate(x, v_start, v_end, dt, A6, col, C, F)
    kk.predict_covariance(F, P)
    for r in range(NS):
        P[r, r] += Qc[r] * dt
    kk.symmetrize(P)
    # H rows: i = Phi / L_m, theta_r, theta_e, (thetadot_r = h_r / I_r)
    H = np.zeros((nz, NS))
    H[0, 0] = 1.0 / C[C_LM]
    H[1, 4] = 1.0
    H[2, 3] = 1.0
    if nz == 4:
        H[3, 1] = 1.0 / C[C_IR]
    y = np.empty(nz)
    for r in range(nz):
        acc = 0.0
        for k in range(NS):
            acc += H[r, k] * x[k]
        y[r] = z[r] - acc
    kk.joseph_update(x, P, H, y, Rdiag[:nz].copy())
    return kk.positive_definite(P)


@njit(cache=True)
def _outputs(x, P, t, v_held, C, prev, has_prev, out):
    """The Estimate of filters._estimate into `out`; updates `prev` (interval power flows)."""
    LM, IR, IJ = C[C_LM], C[C_IR], C[C_IJ]
    kr2, kr, lp = C[C_KR2], C[C_KR], C[C_LP]
    G_er, G_je, b_e = C[C_GER], C[C_GJE], C[C_BE]
    phi, h_r, h_j, th = x[0], x[1], x[2], x[3]
    i_m, w_r, w_j = phi / LM, h_r / IR, h_j / IJ
    sin_t, cos_t = math.sin(th), math.cos(th)
    stretch = kr * (1.0 - cos_t)
    tau_ee = kr2 * sin_t * (stretch + lp)
    Kt = 2.0 * kr2 * kr * sin_t * sin_t + (kr2 * kr + kr2 * lp) * cos_t - kr2 * kr
    psi = (i_m, w_r, w_j, tau_ee)
    scale = (1.0 / LM, 1.0 / IR, 1.0 / IJ, Kt)
    for k in range(4):
        out[O_X + k] = x[k]
        out[O_PSI + k] = psi[k]
        out[O_PSI_VAR + k] = P[k, k] * scale[k] * scale[k]
        for c in range(4):
            out[O_P + 4 * k + c] = P[k, c]
    w_e = w_r / G_er - G_je * w_j
    out[O_JOINT_TORQUE] = G_je * (tau_ee + b_e * w_e)
    g1 = G_je * b_e / (G_er * IR)
    g2 = -(G_je**2) * b_e / IJ
    g3 = G_je * Kt
    out[O_JOINT_TORQUE_VAR] = (
        g1 * g1 * P[1, 1]
        + g2 * g2 * P[2, 2]
        + g3 * g3 * P[3, 3]
        + 2.0 * (g1 * g2 * P[1, 2] + g1 * g3 * P[1, 3] + g2 * g3 * P[2, 3])
    )
    e0 = 0.5 * phi * i_m
    e1 = 0.5 * h_r * w_r
    e2 = 0.5 * h_j * w_j
    e3 = 0.5 * C[C_KE] * ((stretch + lp) ** 2 - lp**2)
    tau_ext = x[5]
    out[O_THETA_R] = x[4]
    out[O_TAU_EXT] = tau_ext
    out[O_TAU_EXT_VAR] = P[5, 5]
    out[O_HAS_POWER] = 0.0
    if has_prev:
        dt = t - prev[0]
        i0, wr0, wj0, we0, te0 = prev[1], prev[2], prev[3], prev[4], prev[5]
        pw = out[O_POWER : O_POWER + 11]
        pw[0] = v_held * 0.5 * (i0 + i_m)
        pw[1] = C[C_RM] * 0.5 * (i0 * i0 + i_m * i_m)
        pw[2] = (e0 - prev[6]) / dt
        pw[3] = C[C_KT] * 0.5 * (i0 * wr0 + i_m * w_r)
        pw[4] = (e1 - prev[7]) / dt
        pw[5] = C[C_BR] * 0.5 * (wr0 * wr0 + w_r * w_r)
        pw[6] = (e3 - prev[9]) / dt
        pw[7] = b_e * 0.5 * (we0 * we0 + w_e * w_e)
        pw[8] = (e2 - prev[8]) / dt
        pw[9] = C[C_BJ] * 0.5 * (wj0 * wj0 + w_j * w_j)
        pw[10] = 0.5 * (te0 * wj0 + tau_ext * w_j)
        unmodelled = pw[0] - (
            pw[1] + pw[2] + pw[4] + pw[5] + pw[6] + pw[7] + pw[8] + pw[9] + pw[10]
        )
        out[O_UNMODELLED] = unmodelled
        out[O_ENERGY_UNMODELLED] += unmodelled * dt
        out[O_HAS_POWER] = 1.0
    prev[0], prev[1], prev[2], prev[3], prev[4], prev[5] = t, i_m, w_r, w_j, w_e, tau_ext
    prev[6], prev[7], prev[8], prev[9] = e0, e1, e2, e3


class CompiledHypoSeaEkf:
    """`HypoSeaFilter` (kind 'ekf') with the per-sample work compiled; same API and outputs.

    `step(m)` returns an `Estimate` like the reference; `step_values(...)` returns the outputs
    as one array (layout O_*, reused: read it before the next step), for the 1 kHz node.
    """

    def __init__(self, params: HypoSeaParams, config: FilterConfig | None = None):
        """Model parameters (e.g. identified) and tuning (config.kind must be 'ekf')."""
        config = config or FilterConfig()
        if config.kind != 'ekf':
            raise ValueError(f'CompiledHypoSeaEkf is an EKF; filter kind {config.kind!r}')
        # The reference owns the model algebra (A matrices, noise, initialization, repair).
        self._ref = HypoSeaFilter(params, config)
        self.config = config
        self.counters: Counters = self._ref.counters
        self._x = np.zeros(NS)
        self._P = np.eye(NS)
        self._z = np.zeros(4)
        self._out = np.zeros(N_OUT)
        self._prev = np.zeros(N_PREV)
        self._has_prev = False
        self._t: float | None = None
        self._v_prev: float | None = None
        self._Qc = np.diag(self._ref._Qc).copy()
        self._set_arrays()

    # --- parameters -----------------------------------------------------------------------
    def set_params(self, params: HypoSeaParams) -> None:
        """Use new model parameters from the next step on (as HypoSeaFilter.set_params)."""
        self._ref.set_params(params)
        self._set_arrays()

    def _set_arrays(self) -> None:
        ref = self._ref
        p = ref.params
        C = np.zeros(N_C)
        C[C_LM], C[C_IR], C[C_IJ] = p.L_m, p.I_r, p.I_j
        C[C_KR2], C[C_KR], C[C_LP] = ref._Kr2, ref._Kr, p.l_p
        C[C_GER], C[C_GJE], C[C_BE] = p.G_er, p.G_je, p.b_e
        C[C_RM], C[C_KT], C[C_BR], C[C_BJ], C[C_KE] = p.R_m, p.K_T, p.b_r, p.b_j, p.K_e
        C[C_MAX_SUBSTEP] = self.config.max_substep
        w_std = 2.0 * math.pi / p.encoder_counts / 1e-3  # one count per ms (as the reference)
        C[C_W_VAR] = w_std**2
        self._C = C
        self._A6 = np.ascontiguousarray(ref._A6)
        self._col = np.ascontiguousarray(ref._spring_col)
        self._Rdiag = np.array([*np.diag(ref.R), w_std**2])

    @property
    def params(self) -> HypoSeaParams:
        """The parameters in use (load inertia included)."""
        return self._ref.params

    @property
    def configured_params(self) -> HypoSeaParams:
        """The parameters the filter was made with (online identification never moves them)."""
        return self._ref.configured_params

    @property
    def base_params(self) -> HypoSeaParams:
        """The parameters as given (without config.load_inertia)."""
        return self._ref.base_params

    @property
    def state(self) -> FloatArray:
        """Current 6-state estimate."""
        return self._x.copy()

    @property
    def covariance(self) -> FloatArray:
        """Current 6x6 covariance."""
        return self._P.copy()

    # --- the step ---------------------------------------------------------------------------
    def step_values(
        self,
        t: float,
        current: float,
        rotor_angle: float,
        deflection: float,
        voltage: float,
        rotor_velocity: float = math.nan,
    ) -> FloatArray:
        """Fuse one sample (as HypoSeaFilter.step); the outputs array (layout O_*).

        Raises MeasurementError (counted) for a non-finite or backwards sample.
        """
        finite = math.isfinite(t + current + rotor_angle + deflection + voltage)
        if not finite or (self._t is not None and t <= self._t):
            self._ref._t = self._t  # the reference's checks: its message, its counters
            self._ref.validate(Measurement(t, current, rotor_angle, deflection, voltage))
        v_held = voltage if self._v_prev is None else self._v_prev
        if self._t is None or t - self._t > self.config.max_gap:
            m = Measurement(t, current, rotor_angle, deflection, voltage, rotor_velocity)
            if self._t is not None:
                self.counters.long_gaps += 1
                self.counters.reinitializations += 1
                inflation, tau_ext = self.config.reinit_inflation, float(self._x[5])
            else:
                inflation, tau_ext = 1.0, 0.0
            s0, P0 = self._ref._initial(m, inflation, tau_ext)
            self._x[:] = s0
            self._P[:, :] = P0
            self._has_prev = False
        else:
            z = self._z
            z[0], z[1], z[2] = current, rotor_angle, deflection
            nz = 3
            if math.isfinite(rotor_velocity):
                z[3] = rotor_velocity
                nz = 4
            definite = _predict_update(
                self._x, self._P, z, nz, self._Rdiag, self._Qc, v_held, voltage,
                t - self._t, self._A6, self._col, self._C,
            )  # fmt: skip
            if not math.isfinite(float(self._x.sum() + self._P.sum())):
                # the step left NaN or inf: restart from this sample (filters.py does too)
                m = Measurement(t, current, rotor_angle, deflection, voltage, rotor_velocity)
                self.counters.divergences += 1
                self.counters.reinitializations += 1
                s0, P0 = self._ref._initial(m, self.config.reinit_inflation, 0.0)
                self._x[:] = s0
                self._P[:, :] = P0
                self._has_prev = False
            elif not definite:
                self._P[:, :] = self._ref._repair(self._P)  # counts the repair
        self._t = t
        self._v_prev = voltage
        self.counters.fused += 1
        _outputs(self._x, self._P, t, v_held, self._C, self._prev, self._has_prev, self._out)
        self._has_prev = True
        return self._out

    def step(self, m: Measurement) -> Estimate:
        """Fuse one sample; the reference's Estimate (raises MeasurementError if rejected)."""
        o = self.step_values(
            m.t, m.current, m.rotor_angle, m.deflection, m.voltage, m.rotor_velocity
        )
        power = None
        if o[O_HAS_POWER]:
            power = PowerFlows(**{f: float(o[O_POWER + k]) for k, f in enumerate(POWER_FIELDS)})
        return Estimate(
            t=m.t,
            x=o[O_X : O_X + 4].copy(),
            P=o[O_P : O_P + 16].reshape(4, 4).copy(),
            psi=o[O_PSI : O_PSI + 4].copy(),
            psi_var=o[O_PSI_VAR : O_PSI_VAR + 4].copy(),
            theta_r=float(o[O_THETA_R]),
            tau_ext=float(o[O_TAU_EXT]),
            tau_ext_var=float(o[O_TAU_EXT_VAR]),
            joint_torque=float(o[O_JOINT_TORQUE]),
            joint_torque_var=float(o[O_JOINT_TORQUE_VAR]),
            power=power,
            energy_unmodelled=float(o[O_ENERGY_UNMODELLED]),
        )

    @property
    def energy_unmodelled(self) -> float:
        """Time integral of the unmodelled power since start [J]."""
        return float(self._out[O_ENERGY_UNMODELLED])


FILTER_BACKENDS = ('compiled', 'filterpy')


def make_filter(
    params: HypoSeaParams, config: FilterConfig | None = None, backend: str = 'compiled'
) -> HypoSeaFilter | CompiledHypoSeaEkf:
    """The filter a node runs: the compiled EKF, or the filterpy reference (any UKF)."""
    config = config or FilterConfig()
    if backend not in FILTER_BACKENDS:
        raise ValueError(f'filter backend {backend!r}: allowed {list(FILTER_BACKENDS)}')
    if backend == 'compiled' and config.kind == 'ekf':
        return CompiledHypoSeaEkf(params, config)
    return HypoSeaFilter(params, config)
