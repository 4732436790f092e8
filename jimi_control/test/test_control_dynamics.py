"""Every Jacobian the controller uses, against finite differences at seeded configurations."""

import numpy as np
import pinocchio as pin
import pytest

from jimi_control.dynamics import RobotDynamics
from jimi_description.params import load_robot


@pytest.fixture(scope='module', params=['compiled', 'pinocchio'])
def dyn(request):
    return RobotDynamics(load_robot('design'), request.param)


def _configs(n=12, seed=3):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        q = np.array([rng.uniform(-1, 1), rng.uniform(0.4, 1.0), *rng.uniform(-0.8, 0.8, 3)])
        v = rng.uniform(-2.0, 2.0, 5)
        yield q, v


def _fd_jacobian(f, q, h=1e-6):
    cols = []
    for i in range(5):
        dq = np.zeros(5)
        dq[i] = h
        cols.append((f(q + dq) - f(q - dq)) / (2 * h))
    return np.array(cols).T


def test_foot_and_com_jacobians_match_finite_differences(dyn):
    for q, v in _configs():
        snap = dyn.snapshot(q, v)
        J_foot = _fd_jacobian(lambda x, v=v: dyn.snapshot(x, v).foot, q)
        J_com = _fd_jacobian(lambda x, v=v: dyn.snapshot(x, v).com, q)
        np.testing.assert_allclose(snap.J_foot, J_foot, atol=1e-7)
        np.testing.assert_allclose(snap.J_com, J_com, atol=1e-7)


def test_jdot_v_matches_the_derivative_of_j_along_the_motion(dyn):
    # d/dt (J(q) v) at constant v = (dJ/dq . v) v = Jdot v
    h = 1e-6
    for q, v in _configs(seed=5):
        snap = dyn.snapshot(q, v)
        plus, minus = dyn.snapshot(q + h * v, v), dyn.snapshot(q - h * v, v)
        fd_foot = (plus.J_foot @ v - minus.J_foot @ v) / (2 * h)
        fd_com = (plus.J_com @ v - minus.J_com @ v) / (2 * h)
        np.testing.assert_allclose(snap.Jdot_v_foot, fd_foot, atol=1e-6)
        np.testing.assert_allclose(snap.Jdot_v_com, fd_com, atol=1e-6)


def test_mass_matrix_is_symmetric_positive_definite_and_total_mass(dyn):
    for q, v in _configs():
        snap = dyn.snapshot(q, v)
        np.testing.assert_allclose(snap.M, snap.M.T, atol=1e-12)
        assert np.all(np.linalg.eigvalsh(snap.M) > 0)
        assert snap.M[0, 0] == pytest.approx(10.7)  # m_s + m_t + m_b (Table 3.1)


def test_centroidal_angular_momentum_is_equation_5_6(dyn):
    """L_c = sum I_i thetadot_i + sum m_i (d_i - d_c) x ddot_i (thesis CCW, planar)."""
    robot = dyn.params
    links = {'shank_com': robot.shank, 'thigh_com': robot.thigh, 'body_com': robot.body}
    model, data = dyn.model, dyn.data
    for q, v in _configs(seed=11):
        snap = dyn.snapshot(q, v)
        pin.forwardKinematics(model, data, q, v)
        pin.updateFramePlacements(model, data)
        rates = {'body_com': v[2], 'thigh_com': v[2] + v[3], 'shank_com': v[2] + v[3] + v[4]}
        L = 0.0
        for frame, link in links.items():
            fid = model.getFrameId(frame)
            d = data.oMf[fid].translation[[0, 2]] - snap.com
            vel = pin.getFrameVelocity(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
            dd = vel.linear[[0, 2]]
            L += link.inertia * rates[frame] + link.mass * (d[0] * dd[1] - d[1] * dd[0])
        assert snap.L_c == pytest.approx(L, abs=1e-9)


def test_com_torque_of_a_grf_is_the_planar_moment(dyn):
    q, v = next(_configs())
    snap = dyn.snapshot(q, v)
    r = snap.foot - snap.com
    f = np.array([12.0, 300.0])
    assert snap.com_torque(f) == pytest.approx(r[0] * f[1] - r[1] * f[0])


def test_non_finite_or_misshapen_state_is_refused(dyn):
    from jimi_control.errors import StateError

    with pytest.raises(StateError, match='non-finite'):
        dyn.snapshot(np.array([0, 1, np.nan, 0, 0]), np.zeros(5))
    with pytest.raises(StateError, match='shape'):
        dyn.snapshot(np.zeros(4), np.zeros(5))


def test_leg_kinematics_is_the_snapshot_leg_and_its_jacobian(dyn):
    # The positions-only path the flight IK iterates on must agree with the full snapshot.
    for q, v in _configs(seed=7):
        snap = dyn.snapshot(q, v)
        leg, J_leg = dyn.leg_kinematics(q)
        np.testing.assert_allclose(leg, snap.leg, atol=1e-12)
        np.testing.assert_allclose(J_leg, snap.J_foot - snap.J_com, atol=1e-12)
        np.testing.assert_allclose(
            J_leg, _fd_jacobian(lambda x: dyn.leg_kinematics(x)[0], q), atol=1e-7
        )


def test_compiled_snapshot_equals_the_pinocchio_reference():
    robot = load_robot('as_built')
    fast, ref = RobotDynamics(robot, 'compiled'), RobotDynamics(robot, 'pinocchio')
    fields = ('M', 'h', 'foot', 'foot_vel', 'J_foot', 'Jdot_v_foot', 'com', 'com_vel', 'J_com')
    for q, v in _configs(n=30, seed=11):
        a, b = fast.snapshot(q, v), ref.snapshot(q, v)
        for name in (*fields, 'Jdot_v_com'):
            np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=1e-9, atol=1e-11)
        assert a.L_c == pytest.approx(b.L_c, rel=1e-9, abs=1e-11)
        assert fast.com_height(q) == pytest.approx(ref.com_height(q), rel=1e-12)
        for x, y in zip(fast.leg_kinematics(q), ref.leg_kinematics(q), strict=True):
            np.testing.assert_allclose(x, y, atol=1e-12)


def test_unknown_backend_is_refused_with_the_allowed_ones():
    from jimi_control.errors import ControlParameterError

    with pytest.raises(ControlParameterError, match=r"backend = 'fast'.*compiled.*pinocchio"):
        RobotDynamics(load_robot('design'), 'fast')
