"""HypoSEA EKF / UKF against the independent truth simulation: accuracy, robustness, counters."""

import math

import numpy as np
import pytest

from jimi_description.params import load_robot
from jimi_estimator.errors import EstimatorParameterError, MeasurementError
from jimi_estimator.filters import FilterConfig, HypoSeaFilter, Measurement
from jimi_estimator.simulate import SensorNoise, simulate

P = load_robot('as_built').actuators['knee']


@pytest.fixture(scope='module')
def hop():
    return simulate(P, 2.0, 'hopping', seed=11)


def run(r, kind, mutate=None):
    f = HypoSeaFilter(P, FilterConfig(kind=kind))
    out = {}
    for k in np.flatnonzero(r.received):
        m = Measurement(
            r.stamp[k], r.meas_current[k], r.meas_theta_r[k], r.meas_theta_e[k], r.meas_voltage[k]
        )
        if mutate is not None:
            m = mutate(k, m)
            if m is None:
                continue
        try:
            out[k] = f.step(m)
        except MeasurementError:
            pass
    return f, out


def rms(a):
    return float(np.sqrt(np.mean(np.square(a))))


@pytest.mark.parametrize('kind', ['ekf', 'ukf'])
def test_filter_tracks_truth_while_hopping(hop, kind):
    f, out = run(hop, kind)
    ks = np.array([k for k in out if k > 300])
    tj = np.array([out[k].joint_torque for k in ks])
    assert rms(tj - hop.joint_torque[ks]) < 1.0  # acceptance: < 1 N m
    wr = np.array([out[k].psi[1] for k in ks])
    assert rms(wr - hop.x[ks, 1] / P.I_r) < 0.05 * rms(hop.x[ks, 1] / P.I_r)
    # joint torque variance is a plausible (not absurd) error scale
    sd = np.sqrt(np.mean([out[k].joint_torque_var for k in ks]))
    assert 0.1 * rms(tj - hop.joint_torque[ks]) < sd < 100 * rms(tj - hop.joint_torque[ks])
    assert f.counters.fused == len(out)
    assert f.counters.covariance_repairs == 0


def test_bad_data_is_rejected_counted_and_filter_keeps_running(hop):
    def mutate(k, m):
        if k % 97 == 0:
            return Measurement(m.t, math.nan, m.rotor_angle, m.deflection, m.voltage)
        if k % 131 == 0:
            return Measurement(m.t - 0.5, m.current, m.rotor_angle, m.deflection, m.voltage)
        if k % 173 == 0:
            return Measurement(m.t, m.current, math.inf, m.deflection, m.voltage)
        return m

    f, out = run(hop, 'ekf', mutate)
    assert f.counters.rejected_nonfinite > 10 and f.counters.rejected_backwards > 10
    ks = np.array([k for k in out if k > 300])
    tj = np.array([out[k].joint_torque for k in ks])
    assert rms(tj - hop.joint_torque[ks]) < 1.0
    assert all(np.all(np.isfinite(out[k].x)) for k in ks)


def test_long_gap_reinitializes_with_inflated_covariance(hop):
    def mutate(k, m):
        return None if 900 <= k < 1100 else m  # 0.2 s of silence

    f, out = run(hop, 'ekf', mutate)
    assert f.counters.reinitializations == 1 and f.counters.long_gaps == 1
    first_after = min(k for k in out if k >= 1100)
    before = max(k for k in out if k < 900)
    assert out[first_after].P[1, 1] > 10 * out[before].P[1, 1]
    ks = np.array([k for k in out if k > 1300])  # recovered
    tj = np.array([out[k].joint_torque for k in ks])
    assert rms(tj - hop.joint_torque[ks]) < 1.0


def test_lost_packets_integrate_over_the_stamp_gap():
    r = simulate(P, 1.0, 'hopping', seed=5, noise=SensorNoise(loss=0.3))
    f, out = run(r, 'ekf')
    assert f.counters.reinitializations == 0
    ks = np.array([k for k in out if k > 300])
    tj = np.array([out[k].joint_torque for k in ks])
    assert rms(tj - r.joint_torque[ks]) < 1.0


def test_covariance_that_is_not_positive_definite_is_repaired_and_counted(hop):
    f, _ = run(hop, 'ekf', lambda k, m: m if k < 200 else None)
    s = f.state
    f._set(s, -np.eye(6))  # a corrupted covariance
    k = 200
    m = Measurement(
        hop.stamp[k],
        hop.meas_current[k],
        hop.meas_theta_r[k],
        hop.meas_theta_e[k],
        hop.meas_voltage[k],
    )
    f.step(m)
    assert f.counters.covariance_repairs >= 1
    assert np.all(np.linalg.eigvalsh(f.covariance) > 0)


def test_config_errors_name_parameter_value_and_range():
    with pytest.raises(EstimatorParameterError, match=r"filter = 'kf'"):
        FilterConfig(kind='kf')
    with pytest.raises(EstimatorParameterError, match=r'max_gap = 0.0 is out of range'):
        FilterConfig(max_gap=0.0)


@pytest.mark.parametrize('kind', ['ekf', 'ukf'])
def test_reported_rotor_velocity_is_fused(hop, kind):
    rng = np.random.default_rng(2)

    def mutate(k, m):
        w = hop.x[k, 1] / P.I_r + rng.normal(0, 0.1)
        return Measurement(m.t, m.current, m.rotor_angle, m.deflection, m.voltage, w)

    _, with_w = run(hop, kind, mutate)
    _, without = run(hop, kind)
    ks = np.array([k for k in with_w if k > 300 and k in without])
    truth = hop.x[ks, 1] / P.I_r
    e_with = rms(np.array([with_w[k].psi[1] for k in ks]) - truth)
    e_without = rms(np.array([without[k].psi[1] for k in ks]) - truth)
    assert e_with < 0.6 * e_without  # a 0.1 rad/s velocity report adds information


def test_lean_update_equals_filterpys_ekf_update():
    from filterpy.kalman import ExtendedKalmanFilter

    from jimi_estimator.filters import _Ekf

    rng = np.random.default_rng(8)
    owner = HypoSeaFilter(P)
    for _ in range(20):
        A = rng.normal(size=(6, 6))
        Pm = A @ A.T + 0.1 * np.eye(6)
        x = rng.normal(size=6)
        H = rng.normal(size=(3, 6))
        R = np.diag(rng.uniform(0.1, 1.0, 3))
        z = rng.normal(size=3)
        ref = ExtendedKalmanFilter(dim_x=6, dim_z=3)
        ref.x, ref.P = x.copy(), Pm.copy()
        ref.update(z, HJacobian=lambda _x, H=H: H, Hx=lambda s, H=H: H @ s, R=R)
        ours = _Ekf(owner)
        ours.x, ours.P = x.copy(), Pm.copy()
        ours.update_linear(z, H, R)
        np.testing.assert_allclose(ours.x, ref.x, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(ours.P, ref.P, rtol=1e-9, atol=1e-12)
