import numpy as np
import pytest

from jimi_control.dynamics import SELECTION, RobotDynamics
from jimi_control.stance_qp import (
    StanceQP,
    StanceTargets,
    analytic_stance_torques,
    build_qp,
)
from jimi_description.model import thesis_to_model
from jimi_description.params import load_robot

LIMIT = np.array([100.0, 100.0])


@pytest.fixture(scope='module')
def dyn():
    return RobotDynamics(load_robot('design'))


def _stance_snapshot(dyn, seed=0, lean=0.0):
    rng = np.random.default_rng(seed)
    theta_b = rng.uniform(-0.2, 0.2)
    theta_t = theta_b + 0.5 + rng.uniform(-0.1, 0.1)
    theta_s = theta_t - 1.0 + lean
    q = thesis_to_model(theta_s, theta_t, theta_b, 0.0, 0.0, dyn.params)
    # a velocity compatible with the pinned foot: the null space of J_foot
    J = dyn.snapshot(q, np.zeros(5)).J_foot
    null = np.linalg.svd(J)[2][2:].T
    v = null @ rng.uniform(-1.0, 1.0, 3)
    return dyn.snapshot(q, v)


def _targets(fz, tc, mu=0.56, limit=LIMIT):
    return StanceTargets(grf_z=fz, com_torque=tc, mu=mu, torque_limit=limit)


def test_solution_obeys_dynamics_contact_cone_and_limits(dyn):
    qp = StanceQP(time_limit=1.0)
    for seed in range(8):
        snap = _stance_snapshot(dyn, seed)
        res = qp.solve_qp(build_qp(snap, _targets(250.0, 5.0)))
        assert res.ok, res.status
        residual = snap.M @ res.qdd + snap.h - SELECTION.T @ res.tau - snap.J_foot.T @ res.grf
        np.testing.assert_allclose(residual, 0.0, atol=1e-2)
        np.testing.assert_allclose(snap.J_foot @ res.qdd + snap.Jdot_v_foot, 0.0, atol=1e-3)
        assert res.grf[1] >= -1e-3
        assert abs(res.grf[0]) <= 0.56 * res.grf[1] + 1e-2
        assert np.all(np.abs(res.tau) <= LIMIT + 1e-3)


def test_unconstrained_optimum_tracks_targets_and_equals_the_thesis_solve(dyn):
    snap = _stance_snapshot(dyn, 1)
    fz, tc = 200.0, 3.0
    qp = StanceQP(time_limit=1.0)
    res = qp.solve_qp(build_qp(snap, _targets(fz, tc, mu=2.0, limit=np.full(2, 1e4))))
    assert res.ok
    assert res.grf[1] == pytest.approx(fz, rel=1e-3)
    assert snap.com_torque(res.grf) == pytest.approx(tc, abs=0.05)
    # (5.1): the same GRF gives the same torques through the direct KKT solve
    tau, _ = analytic_stance_torques(snap, res.grf, np.full(2, 1e4))
    np.testing.assert_allclose(res.tau, tau, rtol=1e-3, atol=0.05)


def test_friction_cone_binds_when_the_com_torque_demands_too_much(dyn):
    snap = _stance_snapshot(dyn, 2)
    qp = StanceQP(time_limit=1.0)
    res = qp.solve_qp(build_qp(snap, _targets(150.0, 60.0, mu=0.3)))
    assert res.ok
    assert abs(res.grf[0]) == pytest.approx(0.3 * res.grf[1], rel=1e-3, abs=0.05)


def test_torque_limits_bind(dyn):
    snap = _stance_snapshot(dyn, 3)
    qp = StanceQP(time_limit=1.0)
    res = qp.solve_qp(build_qp(snap, _targets(2000.0, 0.0, limit=np.array([20.0, 20.0]))))
    assert res.ok
    assert np.max(np.abs(res.tau)) == pytest.approx(20.0, abs=1e-2)
    assert res.grf[1] < 2000.0


def test_warm_start_needs_fewer_iterations_on_a_nearby_problem(dyn):
    snap = _stance_snapshot(dyn, 4)
    cold = StanceQP(time_limit=1.0).solve_qp(build_qp(snap, _targets(220.0, 4.0, mu=0.3)))
    qp = StanceQP(time_limit=1.0)
    qp.solve_qp(build_qp(snap, _targets(220.0, 4.0, mu=0.3)))
    warm = qp.solve_qp(build_qp(snap, _targets(221.0, 4.0, mu=0.3)))
    assert warm.ok and cold.ok
    assert warm.iterations <= cold.iterations


def test_late_solve_is_reported_not_used(dyn):
    snap = _stance_snapshot(dyn, 5)
    qp = StanceQP(time_limit=1.0)
    qp.solve_qp(build_qp(snap, _targets(200.0, 0.0)))
    qp.time_limit = 1e-12  # every solve is now late
    res = qp.solve_qp(build_qp(snap, _targets(201.0, 0.0)))
    assert res.status == 'late' and not res.ok


def test_non_finite_targets_are_refused(dyn):
    from jimi_control.errors import QPError

    with pytest.raises(QPError, match='non-finite'):
        build_qp(_stance_snapshot(dyn, 6), _targets(float('nan'), 0.0))
