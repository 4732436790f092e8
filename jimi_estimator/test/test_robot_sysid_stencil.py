"""The rotor equation in stencil form (robot_sysid._rotor_terms) against an exact simulation.

A motor (R_m, L_m, K_T) turns a rotor (I_r, b_r) against a spring; the voltage is a multisine
plus a step every 1 ms period, held over the period, as a torque loop's is. The state is
propagated exactly (the matrix exponential of the linear system under a zero-order hold) and
sampled once per period, as a board samples it.
"""

import numpy as np
from scipy.linalg import expm
from scipy.signal import sosfiltfilt

from jimi_estimator.finite_diff import uniform_central_derivative as derivative
from jimi_estimator.robot_sysid import (
    _period_mean_current,
    _rotor_damping,
    _rotor_terms,
    _RotorSignals,
    _shifted,
    _stencil_mean,
)
from jimi_estimator.sysid import low_pass

H = 1e-3  # [s] the board's period
R_M, L_M, K_T = 2.64, 2.76e-3, 0.30  # [ohm, H, N m/A]
I_R, B_R, K_SPRING = 1.2e-4, 2.0e-4, 0.5  # [kg m^2, N m s/rad, N m/rad] rotor side


def _sampled_run(seconds=6.0, seed=0):
    rng = np.random.default_rng(seed)
    n = round(seconds / H)
    t = np.arange(n) * H
    v = sum(4.0 * np.sin(2 * np.pi * f * t + rng.uniform(0, 6.3)) for f in (0.7, 1.9, 3.1, 6.3))
    v = v + rng.uniform(-3.0, 3.0, n)  # [V] the loop's step every period
    # x = [i, theta, omega]
    A = np.array(
        [
            [-R_M / L_M, 0.0, -K_T / L_M],
            [0.0, 0.0, 1.0],
            [K_T / I_R, -K_SPRING / I_R, -B_R / I_R],
        ]
    )
    B = np.array([1.0 / L_M, 0.0, 0.0])
    M = np.zeros((4, 4))
    M[:3, :3], M[:3, 3] = A, B
    E = expm(M * H)
    phi, gamma = E[:3, :3], E[:3, 3]
    x = np.zeros((n, 3))
    for k in range(n - 1):
        x[k + 1] = phi @ x[k] + gamma * v[k]
    return v, x[:, 0], x[:, 1]


def _unexplained(drive, theta):
    """RMS of the filtered rotor equation's residual over the RMS of its drive."""
    sos = low_pass(30.0, 1.0 / H)
    rest = I_R * derivative(theta, H, 2, 4) + B_R * derivative(theta, H, 1, 4) + K_SPRING * theta
    e = sosfiltfilt(sos, drive - rest)[500:-500]
    d = sosfiltfilt(sos, drive)[500:-500]
    return float(np.sqrt(np.mean(e**2)) / np.sqrt(np.mean(d**2)))


def test_the_stencil_mean_current_balances_the_rotor_where_the_sampled_current_does_not():
    v, i, theta = _sampled_run()
    raw = {'w_r': derivative(theta, H, 1, 4), 'di': derivative(i, H, 1, 4)}
    y, l_col = _rotor_terms(v, raw, R_M, K_T)
    stencil = _unexplained(y + L_M * l_col, theta)
    sampled = _unexplained(K_T * i, theta)
    assert stencil < 1e-4  # what is left is the differences' own truncation
    assert sampled > 100.0 * stencil  # the sampled current misses the ripple within a period


def test_the_stencil_form_is_exact_only_at_the_voltage_s_true_timing():
    v, i, theta = _sampled_run(seed=1)
    raw = {'w_r': derivative(theta, H, 1, 4), 'di': derivative(i, H, 1, 4)}

    def unexplained(shift):
        y, l_col = _rotor_terms(_shifted(v, shift), raw, R_M, K_T)
        return _unexplained(y + L_M * l_col, theta)

    right = unexplained(0.0)
    assert unexplained(0.1) > 100.0 * right and unexplained(-0.1) > 100.0 * right


def test_the_current_samples_give_each_period_s_mean_current():
    """The winding relaxes exponentially within a held period: its two samples fix the mean."""
    _v, i, theta = _sampled_run(seed=2)
    w_r = derivative(theta, H, 1, 4)
    drift = np.append(K_T / R_M * np.diff(w_r) / H, 0.0)  # [A/s] the back-EMF's, per period
    from_samples = _unexplained(
        K_T * _stencil_mean(_period_mean_current(i, L_M / R_M, H, drift)), theta
    )
    assert from_samples < 1e-4
    assert _unexplained(K_T * i, theta) > 100.0 * from_samples
    # a back-EMF held over each period misses most of it
    held = _period_mean_current(i, L_M / R_M, H, np.zeros_like(i))
    assert _unexplained(K_T * _stencil_mean(held), theta) > 50.0 * from_samples


def _rotor_signals(i, theta):
    sos, margin = low_pass(30.0, 1.0 / H), 500
    cubic = theta**3  # a spring term the rotor does not have: its fit comes out ~0

    def smooth(y):
        return sosfiltfilt(sos, y)[margin:-margin][margin:-margin]

    columns = {
        'a_r': derivative(theta, H, 2, 4),
        'w_r': derivative(theta, H, 1, 4),
        'f1': cubic,
        'f2': theta,  # the rotor's linear spring (G_er = 1)
        'w_e': derivative(cubic, H, 1, 4),
    }
    smoothed = {k: smooth(y) for k, y in columns.items()}
    return _RotorSignals(i, columns['w_r'], H, sos, margin, smoothed)


def test_b_r_from_the_current_samples_moves_with_k_t_only_as_k_t_does():
    """In the stencil form a K_T error of 0.05 % moves b_r by ~10 % (the back-EMF's electrical
    damping K_T^2 / R_m, 170 b_r, sits in b_r's column); on the current samples by 0.05 %."""
    v, i, theta = _sampled_run(seconds=12.0, seed=3)
    est = {'m.R_m': R_M, 'm.L_m': L_M, 'm.K_T': K_T * (1.0 + 5e-4)}
    damping = _rotor_damping([_rotor_signals(i, theta)], 1.0, est, 'm', 1.0)
    assert abs(damping.b_r / B_R - 1.0) < 5e-3, damping.b_r
    # the same fit with the stencil form's drive, which carries the back-EMF
    raw = {'w_r': derivative(theta, H, 1, 4), 'di': derivative(i, H, 1, 4)}
    y, l_col = _rotor_terms(v, raw, R_M, est['m.K_T'])
    sig = _rotor_signals(i, theta)
    drive = sosfiltfilt(sig.sos, y + L_M * l_col)[500:-500][500:-500]
    cols = np.column_stack([sig.smooth[k] for k in ('w_r', 'a_r', 'f1', 'f2', 'w_e')])
    b_r_stencil = np.linalg.lstsq(cols, drive, rcond=None)[0][0]
    assert abs(b_r_stencil / B_R - 1.0) > 0.05, b_r_stencil
