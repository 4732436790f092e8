"""Independent HypoSEA truth simulation + board sensor model, for tests and the acceptance bag.

This is deliberately written from the component equations in scalar form (not from the matrices
of phs.py), integrated with RK4 at a sub-step of the 1 kHz board period with the applied voltage
held (PWM, zero-order hold), so it checks the estimator's model rather than repeating it. It is
used until the suite's simulator (jimi_sim) provides HypoSEA-actuated data.

Two scenarios:
- 'bench': the thesis' identification set-up (6.2.1): the output drives a pendulum of known
  inertia I_L [kg m^2] and gravity moment m g l [N m], so tau_ext = I_L a_j + m g l sin(theta_j)
  is known; the voltage is a PD on a multisine joint reference plus a multisine voltage.
- 'hopping': the output drives a leg-like load unknown to the estimator (inertia plus 40 N m
  stance torque pulses of a 0.45 s hop cycle; joint torque peaks ~65 N m).

The sensor model: rotor and hypocycloid encoders quantized to encoder_counts per revolution,
motor current with Gaussian noise and ADC quantization, bus voltage noise, Bernoulli packet loss;
all seeded.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np
from numpy.typing import NDArray

from jimi_description.params import HypoSeaParams
from jimi_estimator.errors import EstimatorParameterError

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class SensorNoise:
    """Board sensor model."""

    current_std: float = 0.05  # motor current noise [A]
    current_lsb: float = 0.02  # current ADC resolution [A]
    bus_voltage_std: float = 0.05  # bus voltage measurement noise [V]
    loss: float = 0.05  # packet loss probability [-]
    stamp_jitter: float = 0.0  # std of the host stamp around the board time [s]


@dataclass(frozen=True)
class Load:
    """Joint-side load beyond the actuator's own I_j."""

    inertia: float = 0.05  # I_L [kg m^2]
    mgl: float = 2.0  # gravity moment amplitude m g l [N m] (pendulum, tau = mgl sin theta_j)
    stance_peak: float = 0.0  # peak stance torque [N m] (hopping), 0 = none
    hop_period: float = 0.45  # [s]
    stance_time: float = 0.2  # [s]


@dataclass
class SimResult:
    """Sampled record: 'truth' at every board tick, 'received' mask marks delivered packets."""

    t: FloatArray  # board stamps [s], every tick
    received: NDArray[np.bool_]
    # truth
    x: FloatArray  # (n, 4) PH state [Phi V s, h_r N m s, h_j N m s, theta_e rad]
    theta_r: FloatArray  # [rad]
    theta_j: FloatArray  # [rad]
    tau_ext: FloatArray  # external torque as the estimator's model sees it [N m]
    joint_torque: FloatArray  # G_je (tau_ee + b_e thetadot_e) [N m]
    v_a: FloatArray  # applied voltage, true [V]
    # measured (board report)
    meas_theta_r: FloatArray
    meas_theta_e: FloatArray
    meas_current: FloatArray
    meas_bus_voltage: FloatArray
    duty: FloatArray
    stamp: FloatArray  # host stamp [s]

    @property
    def meas_voltage(self) -> FloatArray:
        """applied_voltage the board reports: duty * measured bus voltage [V]."""
        return self.duty * self.meas_bus_voltage


def _stance_torque(t: float, load: Load) -> float:
    if load.stance_peak == 0.0:
        return 0.0
    phase = t % load.hop_period
    if phase >= load.stance_time:
        return 0.0
    return load.stance_peak * math.sin(math.pi * phase / load.stance_time)


def simulate(
    p: HypoSeaParams,
    duration: float,
    scenario: str = 'bench',
    seed: int = 0,
    noise: SensorNoise | None = None,
    load: Load | None = None,
    rate: float = 1000.0,
    substeps: int = 5,
    r_m_drift: float = 0.0,
    ff_sign: float = 1.0,
) -> SimResult:
    """Simulate duration [s] at the board rate [Hz]; r_m_drift: relative R_m rise over the run."""
    if scenario not in ('bench', 'hopping'):
        raise EstimatorParameterError(f'scenario = {scenario!r}: allowed bench, hopping')
    if not 0.0 < duration <= 3600.0:
        raise EstimatorParameterError(f'duration = {duration} is out of range: allowed (0, 3600]')
    noise = noise or SensorNoise()
    if load is None:
        load = Load() if scenario == 'bench' else Load(inertia=0.15, mgl=0.0, stance_peak=40.0)
    rng = np.random.default_rng(seed)
    n = round(duration * rate)
    dt = 1.0 / rate
    h = dt / substeps
    L, K_T, I_r, I_j = p.L_m, p.K_T, p.I_r, p.I_j
    b_r, b_e, b_j, G_er, G_je = p.b_r, p.b_e, p.b_j, p.G_er, p.G_je
    Kr2, Kr = p.K_e * 2.0 * p.r, 2.0 * p.r
    I_tot = I_j + load.inertia
    # Random multisines (seeded): joint reference and voltage excitation.
    gentle = 0.3 if scenario == 'hopping' else 1.0  # hopping: the load does the work
    f_ref = rng.uniform(0.3, 3.0, 5)
    a_ref = rng.uniform(0.05, 0.25, 5) * gentle
    ph_ref = rng.uniform(0, 2 * np.pi, 5)
    f_v = rng.uniform(2.0, 60.0, 12)
    a_v = rng.uniform(0.5, 2.0, 12) * gentle
    ph_v = rng.uniform(0, 2 * np.pi, 12)

    def deriv(s: list[float], v: float, t: float, R: float) -> list[float]:
        phi, hr, hj, th = s
        i = phi / L
        wr = hr / I_r
        wj = hj / I_tot
        tau_ee = Kr2 * math.sin(th) * (Kr * (1.0 - math.cos(th)) + p.l_p)
        we = wr / G_er - G_je * wj
        tau_e = tau_ee + b_e * we
        th_j = state_thj[0]
        tau_load = load.mgl * math.sin(th_j) + _stance_torque(t, load)
        return [
            v - R * i - K_T * wr,
            K_T * i - b_r * wr - tau_e / G_er,
            G_je * tau_e - b_j * wj - tau_load,
            we,
        ]

    state_thj = [0.0]
    s = [0.0, 0.0, 0.0, 0.0]
    theta_j = 0.0
    out_x = np.empty((n, 4))
    out_thr = np.empty(n)
    out_thj = np.empty(n)
    out_tau_ext = np.empty(n)
    out_tj = np.empty(n)
    out_v = np.empty(n)
    duty = np.empty(n)
    bus = 42.0 + 0.3 * np.sin(2 * np.pi * np.arange(n) * dt / 20.0)  # slow battery sag [V]
    kp, kd = 60.0, 2.0  # joint PD of the excitation controller [V/rad, V s/rad]
    kp_r, kd_r = 3.0, 0.08  # hopping: rotor PD [V/rad, V s/rad]
    for k in range(n):
        t = k * dt
        R = p.R_m * (1.0 + r_m_drift * t / duration)
        wj = s[2] / I_tot
        ref = float(np.sum(a_ref * np.sin(2 * np.pi * f_ref * t + ph_ref)))
        v_exc = float(np.sum(a_v * np.sin(2 * np.pi * f_v * t + ph_v)))
        if scenario == 'hopping':
            # rotor position loop (stiff motor, the spring takes the stance load)
            theta_r_now = G_er * (G_je * theta_j + s[3])
            v_cmd = kp_r * (G_er * G_je * ref - theta_r_now) - kd_r * s[1] / I_r + v_exc
            # feed-forward of the stance load through the spring: hold the rotor against it
            v_cmd += ff_sign * p.R_m / K_T * _stance_torque(t, load) / (G_je * G_er)
        else:
            v_cmd = kp * (ref - theta_j) - kd * wj + v_exc
        d = max(-1.0, min(1.0, v_cmd / bus[k]))
        v = d * bus[k]
        # record the sample taken at t (before the step)
        th_e = s[3]
        theta_r = G_er * (G_je * theta_j + th_e)
        wr = s[1] / I_r
        tau_ee = Kr2 * math.sin(th_e) * (Kr * (1.0 - math.cos(th_e)) + p.l_p)
        tau_e = tau_ee + b_e * (wr / G_er - G_je * wj)
        out_x[k] = [s[0], s[1], I_j * wj, th_e]
        out_thr[k] = theta_r
        out_thj[k] = theta_j
        out_tj[k] = G_je * tau_e
        out_v[k] = v
        duty[k] = d
        # tau_ext seen by a model with joint inertia I_j: I_L a_j + tau_load (a_j from the step)
        tau_load = load.mgl * math.sin(theta_j) + _stance_torque(t, load)
        a_j = (G_je * tau_e - b_j * wj - tau_load) / I_tot
        out_tau_ext[k] = load.inertia * a_j + tau_load
        for j in range(substeps):
            tt = t + j * h
            state_thj[0] = theta_j
            k1 = deriv(s, v, tt, R)
            s2 = [a + 0.5 * h * b for a, b in zip(s, k1, strict=True)]
            state_thj[0] = theta_j + 0.5 * h * s[2] / I_tot
            k2 = deriv(s2, v, tt + 0.5 * h, R)
            s3 = [a + 0.5 * h * b for a, b in zip(s, k2, strict=True)]
            state_thj[0] = theta_j + 0.5 * h * s2[2] / I_tot
            k3 = deriv(s3, v, tt + 0.5 * h, R)
            s4 = [a + h * b for a, b in zip(s, k3, strict=True)]
            state_thj[0] = theta_j + h * s3[2] / I_tot
            k4 = deriv(s4, v, tt + h, R)
            theta_j += h / 6.0 * (s[2] + 2 * s2[2] + 2 * s3[2] + s4[2]) / I_tot
            s = [
                a + h / 6.0 * (b1 + 2 * b2 + 2 * b3 + b4)
                for a, b1, b2, b3, b4 in zip(s, k1, k2, k3, k4, strict=True)
            ]
        if not all(math.isfinite(c) for c in s):
            raise EstimatorParameterError(f'simulation diverged at t = {t:.3f} s') from None
    q = 2.0 * np.pi / p.encoder_counts
    t_all: FloatArray = np.arange(n, dtype=float) * dt
    received = rng.random(n) >= noise.loss
    received[:8] = True
    current = out_x[:, 0] / L + rng.normal(0.0, noise.current_std, n)
    if noise.current_lsb > 0:
        current = np.round(current / noise.current_lsb) * noise.current_lsb
    return SimResult(
        t=t_all,
        received=received,
        x=out_x,
        theta_r=out_thr,
        theta_j=out_thj,
        tau_ext=out_tau_ext,
        joint_torque=out_tj,
        v_a=out_v,
        meas_theta_r=np.round(out_thr / q) * q,
        meas_theta_e=np.round(out_x[:, 3] / q) * q,
        meas_current=current,
        meas_bus_voltage=bus + rng.normal(0.0, noise.bus_voltage_std, n),
        duty=duty,
        stamp=np.asarray(t_all + rng.normal(0.0, noise.stamp_jitter, n), dtype=float)
        if noise.stamp_jitter
        else t_all,
    )
