"""The compiled HypoSEA EKF equals the filterpy reference on recorded actuator data."""

import math

import numpy as np
import pytest

from jimi_description.params import load_robot
from jimi_estimator.errors import MeasurementError
from jimi_estimator.filters import FilterConfig, HypoSeaFilter, Measurement
from jimi_estimator.hyposea_ekf import CompiledHypoSeaEkf, make_filter
from jimi_estimator.phs import with_parameters
from jimi_estimator.simulate import simulate

P = load_robot('as_built').actuators['knee']


def _measurements(record, rotor_velocity_every=0):
    """The received samples of a record; some with a reported rotor velocity."""
    for k in np.flatnonzero(record.received):
        w = math.nan
        if rotor_velocity_every and k % rotor_velocity_every == 0:
            w = float(record.x[k, 1] / P.I_r)
        yield k, Measurement(
            record.stamp[k], record.meas_current[k], record.meas_theta_r[k],
            record.meas_theta_e[k], record.meas_voltage[k], w,
        )  # fmt: skip


def _assert_same(a, b):
    close = {'rtol': 1e-9, 'atol': 1e-12}
    for name in ('x', 'P', 'psi', 'psi_var'):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), **close)
    for name in ('theta_r', 'tau_ext', 'tau_ext_var', 'joint_torque', 'joint_torque_var'):
        assert getattr(a, name) == pytest.approx(getattr(b, name), rel=1e-9, abs=1e-12)
    assert a.energy_unmodelled == pytest.approx(b.energy_unmodelled, rel=1e-9, abs=1e-12)
    assert (a.power is None) == (b.power is None)
    if a.power is not None:
        for name in ('electrical', 'resistance', 'spring', 'external', 'joint_kinetic'):
            assert getattr(a.power, name) == pytest.approx(
                getattr(b.power, name), rel=1e-9, abs=1e-9
            )
        assert a.power.unmodelled == pytest.approx(b.power.unmodelled, rel=1e-9, abs=1e-9)


@pytest.mark.parametrize('rotor_velocity_every', [0, 3])
def test_compiled_ekf_equals_the_reference_while_hopping(rotor_velocity_every):
    record = simulate(P, 1.5, 'hopping', seed=7)
    assert not record.received.all()  # lost packets: irregular steps are compared too
    ref, fast = HypoSeaFilter(P, FilterConfig()), CompiledHypoSeaEkf(P, FilterConfig())
    for k, m in _measurements(record, rotor_velocity_every):
        _assert_same(fast.step(m), ref.step(m))
        if k == 700:  # the node feeds tracked parameters back mid-run
            new = with_parameters(P, {'R_m': 1.1 * P.R_m})
            ref.set_params(new)
            fast.set_params(new)
    assert fast.counters == ref.counters
    np.testing.assert_allclose(fast.state, ref.state, rtol=1e-9)
    np.testing.assert_allclose(fast.covariance, ref.covariance, rtol=1e-9, atol=1e-15)


def test_compiled_ekf_rejects_counts_and_reinitializes_like_the_reference():
    record = simulate(P, 0.6, 'bench', seed=2)
    ref, fast = HypoSeaFilter(P, FilterConfig()), CompiledHypoSeaEkf(P, FilterConfig())
    for k, (_, m) in enumerate(_measurements(record)):
        if k % 97 == 5:
            m = Measurement(m.t, math.nan, m.rotor_angle, m.deflection, m.voltage)
        if k % 131 == 7:
            m = Measurement(m.t - 0.5, m.current, m.rotor_angle, m.deflection, m.voltage)
        if k == 401:  # a 0.2 s silence: both restart from the measurement, inflated
            m = Measurement(m.t + 0.2, m.current, m.rotor_angle, m.deflection, m.voltage)
        outcomes = []
        for f in (ref, fast):
            try:
                outcomes.append(f.step(m))
            except MeasurementError as exc:
                outcomes.append(str(exc))
        if isinstance(outcomes[0], str):
            assert outcomes[1] == outcomes[0]
        else:
            _assert_same(outcomes[1], outcomes[0])
        if k == 450:
            break
    assert fast.counters == ref.counters
    assert fast.counters.reinitializations == 1 and fast.counters.rejected > 0


def test_make_filter_picks_the_compiled_ekf_and_keeps_the_ukf_on_filterpy():
    assert isinstance(make_filter(P, FilterConfig(kind='ekf')), CompiledHypoSeaEkf)
    assert isinstance(make_filter(P, FilterConfig(kind='ukf')), HypoSeaFilter)
    assert isinstance(make_filter(P, FilterConfig(), backend='filterpy'), HypoSeaFilter)
    with pytest.raises(ValueError, match=r"backend 'numba'.*compiled.*filterpy"):
        make_filter(P, FilterConfig(), backend='numba')


def test_a_step_that_leaves_nan_restarts_both_filters_from_the_sample_and_counts_it():
    record = simulate(P, 0.3, 'hopping', seed=3)
    samples = [m for _, m in _measurements(record)][:120]
    ref, fast = HypoSeaFilter(P, FilterConfig()), CompiledHypoSeaEkf(P, FilterConfig())
    for f in (ref, fast):
        for m in samples[:100]:
            f.step(m)
    # a diverged state (seen live: a saturated, decimated record far outside the model) ...
    poisoned = ref.state.copy()
    poisoned[0] = math.nan
    ref._set(poisoned, ref.covariance)
    fast._x[0] = math.nan
    # ... is not carried on: the next sample restarts each filter from its measurement
    for m in samples[100:]:
        a, b = ref.step(m), fast.step(m)
        assert np.isfinite(a.x).all() and np.isfinite(b.x).all()
        _assert_same(b, a)
    for f in (ref, fast):
        assert (f.counters.divergences, f.counters.reinitializations) == (1, 1)
    assert samples[-1].deflection == pytest.approx(fast.state[3], abs=0.01)
