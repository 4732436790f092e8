"""RTS smoothing of the EKF: smaller errors than filtering, fixed-lag equals full RTS at L."""

import numpy as np

from jimi_description.params import load_robot
from jimi_estimator.filters import FilterConfig, HypoSeaFilter, Measurement
from jimi_estimator.simulate import simulate
from jimi_estimator.smoother import FixedLagSmoother, rts_smooth

P = load_robot('as_built').actuators['knee']


def test_smoother_beats_filter_and_fixed_lag_matches_full_pass():
    r = simulate(P, 1.0, 'hopping', seed=9)
    f = HypoSeaFilter(P, FilterConfig())
    steps, ks = [], []
    lagged = FixedLagSmoother(lag=30)
    lag_out = {}
    f.on_step = steps.append
    for k in np.flatnonzero(r.received):
        n_before = len(steps)
        f.step(
            Measurement(
                r.stamp[k],
                r.meas_current[k],
                r.meas_theta_r[k],
                r.meas_theta_e[k],
                r.meas_voltage[k],
            )
        )
        ks.append(k)
        for s in steps[n_before:]:
            out = lagged.push(s)
            if out is not None:
                lag_out[out[0]] = out[1]
    ks = np.array(ks)
    xs, Ps = rts_smooth(steps)
    filtered = np.array([s.x_post for s in steps])
    sl = slice(200, -50)
    # joint momentum and external torque are the states the future informs most (the load
    # torque is a random walk the filter can only follow late)
    for col, truth in ((2, r.x[ks, 2]), (5, r.tau_ext[ks])):
        err_f = np.sqrt(np.mean((filtered[sl, col] - truth[sl]) ** 2))
        err_s = np.sqrt(np.mean((xs[sl, col] - truth[sl]) ** 2))
        assert err_s < 0.7 * err_f
    assert np.all(np.linalg.eigvalsh(Ps[sl]) > -1e-18)
    # the smoothed covariance is never larger than the filtered one
    Pf = np.array([s.P_post for s in steps])
    assert np.all(
        np.diagonal(Ps[sl], axis1=1, axis2=2) <= np.diagonal(Pf[sl], axis1=1, axis2=2) * (1 + 1e-9)
    )
    # a fixed-lag estimate with lag 30 is close to the full smoother (same data beyond 30 ms
    # hardly matters)
    t = [s.t for s in steps]
    k0 = 300
    gap_lag = np.mean([abs(lag_out[t[k]][5] - xs[k, 5]) for k in range(k0, k0 + 200)])
    gap_filter = np.mean([abs(filtered[k, 5] - xs[k, 5]) for k in range(k0, k0 + 200)])
    assert gap_lag < 0.3 * gap_filter
