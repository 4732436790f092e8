"""EKF / UKF for one HypoSEA on the port-Hamiltonian model (thesis 6.2.3, 6.2.5, 6.7-6.8).

Filter state (6):  s = [Phi_m V s, h_r N m s, h_j N m s, theta_e rad, theta_r rad, tau_ext N m]

- [Phi_m, h_r, h_j, theta_e] is the PH state x of phs.py, propagated by (A_R + A_01) psi + B u.
- theta_r is appended (thetadot_r = h_r / I_r) so that the rotor encoder enters as what it is, an
  angle with quantization noise q^2/12 (q = 2 pi / counts), instead of a numerically
  differentiated velocity (whose noise would be ~ q / (h sqrt 6) and correlated in time).
- tau_ext is an estimated random-walk state, not an input: on the robot the load torque at the
  joint (link inertia, gravity, ground reaction through the leg) is unknown to the actuator's
  board, and the pair of encoders makes it observable (joint acceleration vs spring torque). Its
  random-walk intensity (q_tau_ext) sets how fast it can follow stance loads.

Measurements z = [i_m A, theta_r rad, theta_e rad] (+ thetadot_r rad/s when the board reports
it); tau_ee then follows from theta_e through (4.4). The applied voltage v_a is the known input.
The sample time comes from the stamps (lost packets give a longer step, integrated with RK4
sub-steps of at most max_substep); a gap longer than max_gap re-initializes the filter from the
measurement with inflated covariance. Covariances are symmetrized after every step; a covariance
that is not positive definite is repaired (eigenvalue floor) and counted.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
import math

from filterpy.kalman import ExtendedKalmanFilter, MerweScaledSigmaPoints, UnscentedKalmanFilter
import numpy as np
from numpy.typing import NDArray

from jimi_description.params import HypoSeaParams
from jimi_estimator.errors import EstimatorParameterError, MeasurementError, check_range
from jimi_estimator.phs import HypoSeaModel, PowerFlows

FloatArray = NDArray[np.float64]
NS = 6
_EYE = np.eye(NS)
FILTER_KINDS = ('ekf', 'ukf')


@dataclass(frozen=True)
class FilterConfig:
    """Tuning of the HypoSEA filter (every value validated in __post_init__)."""

    kind: str = 'ekf'  # 'ekf' or 'ukf'
    current_std: float = 0.05  # motor current sensor noise [A]
    voltage_std: float = 0.5  # unmodelled voltage (diode drops, dead time) [V], process noise
    rotor_torque_std: float = 0.05  # unmodelled rotor torque (dry friction, ripple) [N m]
    joint_torque_std: float = 0.5  # unmodelled joint-side torque [N m]
    tau_ext_rate_std: float = 1000.0  # random walk of tau_ext [N m / sqrt(s)]
    kinematic_std: float = 1e-4  # tiny noise on the kinematic rows [rad / sqrt(s)]
    max_gap: float = 0.05  # a longer gap between samples re-initializes [s]
    max_substep: float = 1e-3  # RK4 sub-step of the prediction [s]
    reinit_inflation: float = 10.0  # std multiplier of the initial covariance on re-init [-]
    load_inertia: float = 0.0  # joint-side link inertia added to I_j [kg m^2] (Table 6.1)

    def __post_init__(self) -> None:
        """Refuse values outside their ranges (naming parameter, value and range)."""
        if self.kind not in FILTER_KINDS:
            raise EstimatorParameterError(f'filter = {self.kind!r}: allowed {list(FILTER_KINDS)}')
        check_range('current_std', self.current_std, 1e-6, 10.0)
        check_range('voltage_std', self.voltage_std, 1e-6, 100.0)
        check_range('rotor_torque_std', self.rotor_torque_std, 1e-6, 100.0)
        check_range('joint_torque_std', self.joint_torque_std, 1e-6, 1000.0)
        check_range('tau_ext_rate_std', self.tau_ext_rate_std, 1e-3, 1e6)
        check_range('kinematic_std', self.kinematic_std, 1e-9, 1.0)
        check_range('max_gap', self.max_gap, 1e-4, 10.0)
        check_range('max_substep', self.max_substep, 1e-5, 1e-2)
        check_range('reinit_inflation', self.reinit_inflation, 1.0, 1e6)
        check_range('load_inertia', self.load_inertia, 0.0, 100.0)


@dataclass(frozen=True)
class Measurement:
    """One board sample, as the filter uses it."""

    t: float  # stamp [s]
    current: float  # i_m [A]
    rotor_angle: float  # theta_r [rad]
    deflection: float  # theta_e [rad]
    voltage: float  # applied voltage v_a [V]
    rotor_velocity: float = math.nan  # thetadot_r [rad/s], NaN when not reported


@dataclass
class Counters:
    """What happened to the samples (reported on diagnostics and HypoSeaEstimate)."""

    fused: int = 0
    rejected_nonfinite: int = 0
    rejected_backwards: int = 0
    covariance_repairs: int = 0
    reinitializations: int = 0
    long_gaps: int = 0
    divergences: int = 0  # steps that left a non-finite state: restarted from the sample

    @property
    def rejected(self) -> int:
        """All rejected samples."""
        return self.rejected_nonfinite + self.rejected_backwards


@dataclass(frozen=True)
class Estimate:
    """Filter output after one fused sample."""

    t: float  # [s]
    x: FloatArray  # PH state (4)
    P: FloatArray  # its covariance (4x4)
    psi: FloatArray  # efforts (4)
    psi_var: FloatArray  # their variances (4)
    theta_r: float  # [rad]
    tau_ext: float  # [N m]
    tau_ext_var: float  # [N^2 m^2]
    joint_torque: float  # G_je tau_e [N m]
    joint_torque_var: float  # [N^2 m^2]
    power: PowerFlows | None  # None until the energy differentiator is primed
    energy_unmodelled: float  # [J]


@dataclass(frozen=True)
class StepRecord:
    """What an RTS smoother needs of one EKF step (F is NaN at a (re)initialization)."""

    t: float  # [s]
    x_prior: FloatArray
    P_prior: FloatArray
    F: FloatArray  # d x_k / d x_k-1 of the prediction into this step
    x_post: FloatArray
    P_post: FloatArray


class _Ekf(ExtendedKalmanFilter):
    """filterpy's EKF with our nonlinear prediction (x_prior from RK4, F from the caller)."""

    def __init__(self, owner: HypoSeaFilter):
        super().__init__(dim_x=NS, dim_z=3)
        self._owner = owner
        self._dt = 1e-3
        self._u = np.zeros(2)

    def predict_x(self, u: object = 0) -> None:
        x_now = np.array(self.__dict__['x'], dtype=np.float64)
        x_prior, F = self._owner.propagate(x_now, self._u, self._dt, jacobian=True)
        self.x, self.F = x_prior, F

    def update_linear(self, z: FloatArray, H: FloatArray, R: FloatArray) -> None:
        """Filterpy's EKF update for a linear measurement z = H x + v, Joseph form.

        Without filterpy's per-step overhead (scipy.linalg.inv of S, deepcopy of z, caches).

        Same equations as ExtendedKalmanFilter.update (checked against it in the tests):
        K = P H^T S^-1, x += K (z - H x), P = (I - K H) P (I - K H)^T + K R K^T.
        """
        x = np.asarray(self.__dict__['x'], dtype=np.float64)
        P = np.asarray(self.__dict__['P'], dtype=np.float64)
        PHT = P @ H.T
        S = H @ PHT + R
        K = np.linalg.solve(S, PHT.T).T  # S is symmetric positive definite
        y = z - H @ x
        self.x = x + K @ y
        I_KH = _EYE - K @ H
        self.P = I_KH @ P @ I_KH.T + K @ R @ K.T
        self.K, self.y, self.S = K, y, S


class HypoSeaFilter:
    """EKF or UKF (config.kind) for one HypoSEA; call step() with every received sample."""

    def __init__(self, params: HypoSeaParams, config: FilterConfig | None = None):
        """Model parameters (e.g. identified) and tuning."""
        self.config = config or FilterConfig()
        self.counters = Counters()
        # as configured: online identification moves base_params, never this (its clamp's centre)
        self.configured_params = params
        self.on_step: Callable[[StepRecord], None] | None = None  # EKF only: smoother hook
        self.set_params(params)
        q = 2.0 * math.pi / params.encoder_counts  # encoder quantum [rad]
        self.encoder_var = q * q / 12.0  # uniform quantization noise [rad^2]
        c = self.config
        self.R = np.diag([c.current_std**2, self.encoder_var, self.encoder_var])
        self._Qc = np.diag(
            [
                c.voltage_std**2,
                c.rotor_torque_std**2,
                c.joint_torque_std**2,
                c.kinematic_std**2,
                c.kinematic_std**2,
                c.tau_ext_rate_std**2,
            ]
        )
        self._t: float | None = None
        self._v_prev: float | None = None
        self._prev_sample: tuple[float, ...] | None = None  # for the interval power flows
        self.energy_unmodelled = 0.0
        if c.kind == 'ekf':
            self._ekf: _Ekf | None = _Ekf(self)
            self._ukf: UnscentedKalmanFilter | None = None
        else:
            self._ekf = None
            points = MerweScaledSigmaPoints(NS, alpha=0.5, beta=2.0, kappa=3.0 - NS)
            self._ukf = UnscentedKalmanFilter(
                dim_x=NS, dim_z=3, dt=1e-3, hx=self._hx, fx=self._fx, points=points
            )

    # --- model --------------------------------------------------------------------------
    def set_params(self, params: HypoSeaParams) -> None:
        """Use new model parameters from the next step on (online identification feeds this).

        The filter's joint inertia is I_j + config.load_inertia; tau_ext then is the load
        torque beyond that inertia (stance forces, gravity, coupling with the other links).
        """
        self.base_params = params
        if self.config.load_inertia > 0.0:
            params = replace(params, I_j=params.I_j + self.config.load_inertia)
        self.model = HypoSeaModel(params)
        self.params = self.model.p
        p = self.params
        self._H = np.zeros((3, NS))
        self._H[0, 0] = 1.0 / p.L_m
        self._H[1, 4] = 1.0
        self._H[2, 3] = 1.0
        self._inv = np.array([1.0 / p.L_m, 1.0 / p.I_r, 1.0 / p.I_j])
        a = self.model.A
        # Full 6-state linear part (all but the spring torque column).
        self._A6 = np.zeros((NS, NS))
        self._A6[:4, :3] = a[:, :3] * self._inv
        self._A6[4, 1] = 1.0 / p.I_r  # thetadot_r = h_r / I_r
        self._A6[2, 5] = -1.0  # tau_ext loads the joint
        self._spring_col = np.zeros(NS)
        self._spring_col[:4] = a[:, 3]
        self._Kr2 = p.K_e * 2.0 * p.r
        self._Kr = 2.0 * p.r

    def _f(self, s: FloatArray, v: float) -> FloatArray:
        th = s[3]
        tau_ee = self._Kr2 * math.sin(th) * (self._Kr * (1.0 - math.cos(th)) + self.params.l_p)
        out: FloatArray = self._A6 @ s + self._spring_col * tau_ee
        out[0] += v
        return out

    def _jac(self, s: FloatArray) -> FloatArray:
        J = self._A6.copy()
        th = float(s[3])
        sin_t = math.sin(th)
        Kt = (
            2.0 * self._Kr2 * self._Kr * sin_t * sin_t
            + (self._Kr2 * self._Kr + self._Kr2 * self.params.l_p) * math.cos(th)
            - self._Kr2 * self._Kr
        )  # spring stiffness (4.10)
        J[:, 3] += self._spring_col * Kt
        return J

    def propagate(
        self, s: FloatArray, u: FloatArray, dt: float, jacobian: bool = False
    ) -> tuple[FloatArray, FloatArray]:
        """RK4 over dt [s] in sub-steps <= max_substep; F = ds'/ds if asked.

        u = [v_start, v_end]: the voltage held from the last sample (v_start) over the first
        sub-step; over a gap of lost packets the unknown duties in between are interpolated
        linearly towards the new sample's voltage v_end.
        """
        n = max(1, math.ceil(dt / self.config.max_substep - 1e-9))
        h = dt / n
        v_start = float(u[0])
        v_end = float(u[1]) if len(u) > 1 else v_start
        F = _EYE
        x = np.asarray(s, dtype=float).reshape(NS)
        for j in range(n):
            v = v_start if j == 0 else v_start + (v_end - v_start) * j / n
            if jacobian:
                Jh = self._jac(x) * h
                Jh2 = Jh @ Jh
                step = _EYE + Jh + Jh2 @ (0.5 * _EYE + Jh / 6.0 + Jh2 / 24.0)
                F = step if n == 1 else step @ F
            k1 = self._f(x, v)
            k2 = self._f(x + 0.5 * h * k1, v)
            k3 = self._f(x + 0.5 * h * k2, v)
            k4 = self._f(x + h * k3, v)
            x = x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        return x, F

    def _fx(self, s: FloatArray, dt: float, u: FloatArray) -> FloatArray:
        return self.propagate(s, u, dt)[0]

    def _hx(self, s: FloatArray) -> FloatArray:
        return self._H @ s

    # --- covariance hygiene -----------------------------------------------------------------
    def _repair(self, P: FloatArray) -> FloatArray:
        P = 0.5 * (P + P.T)
        try:
            np.linalg.cholesky(P)
            return P
        except np.linalg.LinAlgError:
            pass
        self.counters.covariance_repairs += 1
        w, V = np.linalg.eigh(P)
        floor = max(float(np.max(np.abs(w))) * 1e-12, 1e-30)
        P = (V * np.maximum(w, floor)) @ V.T
        return 0.5 * (P + P.T)

    def _initial(self, m: Measurement, inflation: float, tau_ext: float) -> tuple:
        p = self.params
        w_r = m.rotor_velocity if math.isfinite(m.rotor_velocity) else 0.0
        w_std = 5.0 if math.isfinite(m.rotor_velocity) else 200.0  # [rad/s]
        s0 = np.array([p.L_m * m.current, p.I_r * w_r, 0.0, m.deflection, m.rotor_angle, tau_ext])
        std = np.array(
            [
                p.L_m * self.config.current_std * 3.0,
                p.I_r * w_std,
                p.I_j * 20.0,
                math.sqrt(self.encoder_var) * 3.0,
                math.sqrt(self.encoder_var) * 3.0,
                100.0,
            ]
        )
        return s0, np.diag((std * inflation) ** 2)

    @property
    def state(self) -> FloatArray:
        """Current 6-state estimate."""
        f = self._ekf if self._ekf is not None else self._ukf
        assert f is not None
        return np.asarray(f.x, dtype=float).reshape(NS)

    @property
    def covariance(self) -> FloatArray:
        """Current 6x6 covariance."""
        f = self._ekf if self._ekf is not None else self._ukf
        assert f is not None
        return np.asarray(f.P, dtype=float)

    def _set(self, s: FloatArray, P: FloatArray) -> None:
        f = self._ekf if self._ekf is not None else self._ukf
        assert f is not None
        f.x = s.copy()
        f.P = P.copy()

    # --- the step ---------------------------------------------------------------------------
    def validate(self, m: Measurement) -> None:
        """Raise MeasurementError for a sample the filter must not use (and count it)."""
        values = (m.t, m.current, m.rotor_angle, m.deflection, m.voltage)
        if not all(math.isfinite(v) for v in values):
            self.counters.rejected_nonfinite += 1
            raise MeasurementError(f'non-finite measurement at t = {m.t!r}') from None
        if self._t is not None and m.t <= self._t:
            self.counters.rejected_backwards += 1
            raise MeasurementError(f'stamp {m.t!r} not after the last one {self._t!r}') from None

    def step(self, m: Measurement) -> Estimate:
        """Fuse one sample; raises MeasurementError (counted) for a rejected one."""
        self.validate(m)
        # The duty reported with sample k-1 was applied over [t_k-1, t_k) (PWM hold).
        v_held = m.voltage if self._v_prev is None else self._v_prev
        u = np.array([v_held, m.voltage])  # [held over the interval, newest] [V]
        if self._t is None or m.t - self._t > self.config.max_gap:
            if self._t is not None:
                self.counters.long_gaps += 1
                self.counters.reinitializations += 1
                inflation = self.config.reinit_inflation
                tau_ext = float(self.state[5])
            else:
                inflation, tau_ext = 1.0, 0.0
            s0, P0 = self._initial(m, inflation, tau_ext)
            self._set(s0, P0)
            if self.on_step is not None:  # a restart: the smoother must not cross it
                self.on_step(StepRecord(m.t, s0, P0, np.full((NS, NS), np.nan), s0, P0))
            self._prev_sample = None
        else:
            dt = m.t - self._t
            try:
                self._predict_update(m, u, dt)
            except np.linalg.LinAlgError:
                pass  # a non-finite covariance: restarted below
            if not math.isfinite(float(self.state.sum() + self.covariance.sum())):
                self._restart_diverged(m)
        self._t = m.t
        self._v_prev = m.voltage
        self.counters.fused += 1
        return self._estimate(m, v_held)

    def _restart_diverged(self, m: Measurement) -> None:
        """The step left NaN or inf (e.g. a saturated record far outside the model)."""
        self.counters.divergences += 1
        self.counters.reinitializations += 1
        s0, P0 = self._initial(m, self.config.reinit_inflation, 0.0)
        self._set(s0, P0)
        self._prev_sample = None

    def _predict_update(self, m: Measurement, u: FloatArray, dt: float) -> None:
        z = np.array([m.current, m.rotor_angle, m.deflection])
        Q = self._Qc * dt
        H, R = self._H, self.R
        if math.isfinite(m.rotor_velocity):
            H = np.vstack([H, np.eye(NS)[1] / self.params.I_r])
            w_std = 2.0 * math.pi / self.params.encoder_counts / 1e-3  # one count per ms
            R = np.diag([*np.diag(self.R), w_std**2])
            z = np.append(z, m.rotor_velocity)
        if self._ekf is not None:
            ekf = self._ekf
            ekf._dt, ekf._u = dt, u
            ekf.Q = Q
            ekf.x = ekf.x.reshape(NS)
            ekf.predict()
            ekf.P = 0.5 * (ekf.P + ekf.P.T)  # checked for definiteness after the update
            prior = (np.array(ekf.x, dtype=float), np.array(ekf.P), np.array(ekf.F))
            ekf.dim_z = z.size
            ekf.update_linear(z, H, R)
            ekf.P = self._repair(ekf.P)
            if self.on_step is not None:
                self.on_step(
                    StepRecord(m.t, *prior, np.array(ekf.x, dtype=float), np.array(ekf.P))
                )
        else:
            ukf = self._ukf
            assert ukf is not None
            ukf.Q = Q
            try:
                ukf.predict(dt=dt, u=u)
            except np.linalg.LinAlgError:
                ukf.P = self._repair(ukf.P + np.eye(NS) * 1e-30)
                ukf.predict(dt=dt, u=u)
            ukf.P = self._repair(ukf.P)
            ukf._dim_z = z.size
            ukf.update(z, R=R, hx=lambda x: H @ x)
            ukf.P = self._repair(ukf.P)

    def _estimate(self, m: Measurement, v_held: float) -> Estimate:
        # Scalar arithmetic on purpose: this runs at 1 kHz per actuator (bench/estimator_steps).
        s, P = self.state, self.covariance
        p = self.params
        phi, h_r, h_j, th = float(s[0]), float(s[1]), float(s[2]), float(s[3])
        i_m, w_r, w_j = phi / p.L_m, h_r / p.I_r, h_j / p.I_j
        sin_t, cos_t = math.sin(th), math.cos(th)
        stretch = self._Kr * (1.0 - cos_t)
        tau_ee = self._Kr2 * sin_t * (stretch + p.l_p)
        Kt = (
            2.0 * self._Kr2 * self._Kr * sin_t * sin_t
            + (self._Kr2 * self._Kr + self._Kr2 * p.l_p) * cos_t
            - self._Kr2 * self._Kr
        )  # (4.10) with K_e 2r = Kr2, 2r = Kr
        psi = np.array([i_m, w_r, w_j, tau_ee])
        scale = np.array([1.0 / p.L_m, 1.0 / p.I_r, 1.0 / p.I_j, Kt])
        psi_var = np.diag(P)[:4] * scale * scale
        w_e = w_r / p.G_er - p.G_je * w_j
        tau_j = p.G_je * (tau_ee + p.b_e * w_e)
        g1 = p.G_je * p.b_e / (p.G_er * p.I_r)
        g2 = -(p.G_je**2) * p.b_e / p.I_j
        g3 = p.G_je * Kt
        jt_var = (
            g1 * g1 * P[1, 1]
            + g2 * g2 * P[2, 2]
            + g3 * g3 * P[3, 3]
            + 2.0 * (g1 * g2 * P[1, 2] + g1 * g3 * P[1, 3] + g2 * g3 * P[2, 3])
        )
        energies = (
            0.5 * phi * i_m,
            0.5 * h_r * w_r,
            0.5 * h_j * w_j,
            0.5 * p.K_e * ((stretch + p.l_p) ** 2 - p.l_p**2),
        )
        tau_ext = float(s[5])
        # Power flows as averages over the interval since the previous fused sample: the
        # voltage held over it times the trapezoid of the current, trapezoids of the
        # dissipations, energy differences for the storages. Instantaneous products of
        # sampled values are biased with a 1 ms PWM hold against a 1 ms electrical time
        # constant (measured: -6 % of the electrical power on exact jimi_sim data).
        now = (m.t, i_m, w_r, w_j, w_e, tau_ext, *energies)
        prev = self._prev_sample
        self._prev_sample = now
        power = None
        if prev is not None:
            dt = m.t - prev[0]
            i0, wr0, wj0, we0, te0 = prev[1:6]
            power = PowerFlows(
                electrical=v_held * 0.5 * (i0 + i_m),
                resistance=p.R_m * 0.5 * (i0 * i0 + i_m * i_m),
                inductance=(energies[0] - prev[6]) / dt,
                electromechanical=p.K_T * 0.5 * (i0 * wr0 + i_m * w_r),
                rotor_kinetic=(energies[1] - prev[7]) / dt,
                rotor_friction=p.b_r * 0.5 * (wr0 * wr0 + w_r * w_r),
                spring=(energies[3] - prev[9]) / dt,
                differential_friction=p.b_e * 0.5 * (we0 * we0 + w_e * w_e),
                joint_kinetic=(energies[2] - prev[8]) / dt,
                joint_friction=p.b_j * 0.5 * (wj0 * wj0 + w_j * w_j),
                external=0.5 * (te0 * wj0 + tau_ext * w_j),
            )
            self.energy_unmodelled += float(power.unmodelled) * dt
        return Estimate(
            t=m.t,
            x=s[:4].copy(),
            P=P[:4, :4].copy(),
            psi=psi,
            psi_var=psi_var,
            theta_r=float(s[4]),
            tau_ext=float(s[5]),
            tau_ext_var=float(P[5, 5]),
            joint_torque=tau_j,
            joint_torque_var=float(jt_var),
            power=power,
            energy_unmodelled=self.energy_unmodelled,
        )
