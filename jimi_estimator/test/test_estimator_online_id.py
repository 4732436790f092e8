"""Recursive WLS with forgetting: converges, tracks a drifting stator resistance."""

import numpy as np
import pytest

from jimi_description.params import load_robot
from jimi_estimator.errors import EstimatorParameterError, MeasurementError
from jimi_estimator.filters import FilterConfig, HypoSeaFilter, Measurement
from jimi_estimator.online_id import ElectricalTracker, RecursiveWLS
from jimi_estimator.phs import with_parameters
from jimi_estimator.simulate import simulate


def test_rwls_without_forgetting_equals_batch_least_squares():
    rng = np.random.default_rng(1)
    X = rng.normal(size=(400, 3))
    y = X @ [1.0, -2.0, 0.5] + rng.normal(0, 0.1, 400)
    rls = RecursiveWLS(np.zeros(3), [1e6] * 3, 1.0)
    for row, yk in zip(X, y, strict=True):
        rls.update(row, yk)
    batch = np.linalg.lstsq(X, y, rcond=None)[0]
    np.testing.assert_allclose(rls.theta, batch, atol=1e-4)


def test_forgetting_tracks_a_step_change():
    rng = np.random.default_rng(2)
    rls = RecursiveWLS([0.0], [100.0], 0.99)
    for k in range(2000):
        a = 1.0 if k < 1000 else 3.0
        phi = rng.normal(size=1)
        rls.update(phi, a * phi[0] + rng.normal(0, 0.01))
    assert rls.theta[0] == pytest.approx(3.0, abs=0.01)
    with pytest.raises(EstimatorParameterError, match=r'forgetting = 0\.0 is out of range'):
        RecursiveWLS([0.0], [1.0], 0.0)


def test_electrical_tracker_follows_resistance_heating_through_the_filter():
    p = load_robot('as_built').actuators['knee']
    r = simulate(p, 12.0, 'hopping', seed=6, r_m_drift=0.25)  # R_m +25 % over the run
    f = HypoSeaFilter(p, FilterConfig())
    tracker = ElectricalTracker(p.R_m, p.K_T, p.L_m, time_constant=2.0)
    estimate = None
    for k in np.flatnonzero(r.received):
        e = f.step(
            Measurement(
                r.stamp[k],
                r.meas_current[k],
                r.meas_theta_r[k],
                r.meas_theta_e[k],
                r.meas_voltage[k],
            )
        )
        out = tracker.update(e.t, r.meas_voltage[k], e.psi[0], e.psi[1])
        if out is not None:
            estimate = out
            if tracker.rls.updates % 200 == 0:  # feed the tracked R_m back (as the node does)
                f.set_params(with_parameters(p, {'R_m': float(out[0])}))
    assert estimate is not None
    # first-order forgetting lags a ramp by its time constant (2 s of a 12 s ramp)
    true_final = p.R_m * (1.0 + 0.25 * (12.0 - 2.0) / 12.0)
    assert estimate[0] == pytest.approx(true_final, rel=0.05)
    assert abs(estimate[0] - p.R_m) > 0.15 * p.R_m  # really moved away from the prior


def test_compiled_tracker_equals_the_reference_on_the_filters_estimates():
    from jimi_estimator.hyposea_ekf import CompiledHypoSeaEkf
    from jimi_estimator.online_id import CompiledElectricalTracker

    p = load_robot('as_built').actuators['knee']
    r = simulate(p, 3.0, 'hopping', seed=4)
    f = CompiledHypoSeaEkf(p, FilterConfig())
    ref = ElectricalTracker(p.R_m, p.K_T, p.L_m, time_constant=2.0)
    fast = CompiledElectricalTracker(p.R_m, p.K_T, p.L_m, time_constant=2.0)
    updates = 0
    for k in np.flatnonzero(r.received):
        e = f.step(
            Measurement(
                r.stamp[k], r.meas_current[k], r.meas_theta_r[k], r.meas_theta_e[k],
                r.meas_voltage[k],
            )
        )  # fmt: skip
        a = ref.update(e.t, r.meas_voltage[k], e.psi[0], e.psi[1])
        b = fast.update(e.t, r.meas_voltage[k], e.psi[0], e.psi[1])
        assert (a is None) == (b is None)
        if a is not None:
            updates += 1
            np.testing.assert_allclose(b, a, rtol=1e-9)
    assert updates > 1000 and fast.rls.updates == ref.rls.updates
    np.testing.assert_allclose(fast.rls.std, ref.rls.std, rtol=1e-9)
    with pytest.raises(MeasurementError, match='does not follow'):
        fast.update(e.t, 1.0, 1.0, 1.0)


def test_a_nan_voltage_or_speed_is_no_evidence_and_does_not_stick():
    from jimi_estimator.online_id import CompiledElectricalTracker

    p = load_robot('as_built').actuators['knee']
    for tracker in (
        ElectricalTracker(p.R_m, p.K_T, p.L_m),
        CompiledElectricalTracker(p.R_m, p.K_T, p.L_m),
    ):
        t, i = 0.0, 2.0
        for k in range(50):
            t += 1e-3
            i = 2.0 + 0.1 * np.sin(0.3 * k)
            tracker.update(t, p.R_m * i + p.K_T * 10.0, i, 10.0)
        theta = np.array(tracker.rls.theta)
        assert tracker.update(t + 1e-3, float('nan'), i, 10.0) is None
        assert tracker.update(t + 2e-3, 12.0, i, float('nan')) is None
        np.testing.assert_array_equal(tracker.rls.theta, theta)
        after = tracker.update(t + 3e-3, p.R_m * i + p.K_T * 10.0, i, 10.0)
        assert after is not None and np.isfinite(after).all()


class _TrackerSayingZero:
    """A tracker whose every update claims R_m ~ 0 (a record with no electrical evidence)."""

    def __init__(self) -> None:
        self.rls = type('Rls', (), {'updates': 0})()

    def update(self, t, v_a, i_m, w_r):
        self.rls.updates += 1
        return np.array([1e-9, 0.3])


@pytest.mark.parametrize('compiled', [False, True])
def test_tracked_resistance_stays_within_half_to_twice_the_configured_value(compiled):
    """Each feed clamps to 0.5-2x the configured R_m, not the last fed one: fed ~0 ohm for
    thousands of updates, the filter's R_m stops at half (it drifted to 1e-24 ohm)."""
    from jimi_estimator.hyposea_ekf import CompiledHypoSeaEkf
    from jimi_estimator.online_id import FEED_EVERY, track_resistance

    params = load_robot('as_built').actuators['knee']
    f = CompiledHypoSeaEkf(params) if compiled else HypoSeaFilter(params)
    tracker = _TrackerSayingZero()
    for k in range(50 * FEED_EVERY):
        track_resistance(tracker, f, k * 1e-3, 10.0, 1.0, 5.0)
    assert f.params.R_m == pytest.approx(0.5 * params.R_m)
    assert f.configured_params.R_m == params.R_m
