"""Pinocchio's M, C qd and g against the sympy closed form in the thesis coordinates.

The closed form (jimi_description.closed_form) is derived from the link kinematics of Fig 3.1
alone; the Pinocchio model uses q = [x_h, z_h, theta_b, hip, knee]. With qdot_thesis = T v
(thesis_velocity_map), the model quantities follow from the thesis ones by
    M_model = T^T M T,   g_model = T^T g,   nle_model - g_model = T^T (M Tdot v + C T v).
"""

import numpy as np
import pinocchio as pin
import pytest

from jimi_description.model import build_model, model_to_thesis, thesis_velocity_map
from jimi_description.params import load_robot

pytest.importorskip('sympy')
from jimi_description.closed_form import closed_form


@pytest.fixture(scope='module', params=['design', 'as_built'])
def robot(request):
    return load_robot(request.param)


@pytest.fixture(scope='module')
def forms(robot):
    return closed_form(robot)


def _tdot_v(robot, q, v):
    """d/dt(T) v: only the foot rows are nonlinear (centripetal terms of the two links)."""
    th = model_to_thesis(q, robot)
    ws, wt = v[2] + v[3] + v[4], v[2] + v[3]
    ls, lt = robot.shank.length, robot.thigh.length
    out = np.zeros(5)
    out[3] = -ls * np.sin(th[0]) * ws**2 - lt * np.sin(th[1]) * wt**2
    out[4] = ls * np.cos(th[0]) * ws**2 + lt * np.cos(th[1]) * wt**2
    return out


def test_mass_matrix_coriolis_and_gravity_match_the_closed_form(robot, forms):
    M_th, C_th, g_th = forms
    jm = build_model(robot)
    data = jm.new_data()
    rng = np.random.default_rng(2024)
    for _ in range(25):
        q = np.concatenate([rng.uniform(-1, 1, 2), rng.uniform(-np.pi, np.pi, 3)])
        v = rng.uniform(-5, 5, 5)
        th = model_to_thesis(q, robot)
        T = thesis_velocity_map(robot, q)
        qd_th = T @ v
        M = pin.crba(jm.model, data, q)
        np.testing.assert_allclose(M, T.T @ M_th(th) @ T, atol=1e-10)
        g = pin.computeGeneralizedGravity(jm.model, data, q)
        np.testing.assert_allclose(g, T.T @ g_th(th), atol=1e-9)
        nle = pin.nle(jm.model, data, q, v)
        expected = T.T @ (M_th(th) @ _tdot_v(robot, q, v) + C_th(th, qd_th) @ qd_th)
        np.testing.assert_allclose(nle - g, expected, atol=1e-9)


def test_closed_form_is_a_valid_lagrangian_system(robot, forms):
    """M symmetric positive definite, Mdot - 2C skew (passivity), gravity only on y_f by mass."""
    M_th, C_th, g_th = forms
    rng = np.random.default_rng(5)
    for _ in range(10):
        th = rng.uniform(-1.5, 1.5, 5)
        qd = rng.uniform(-3, 3, 5)
        M = M_th(th)
        np.testing.assert_allclose(M, M.T, atol=1e-14)
        assert np.all(np.linalg.eigvalsh(M) > 0)
        h = 1e-6
        Mdot = (M_th(th + h * qd) - M_th(th - h * qd)) / (2 * h)
        S = Mdot - 2 * C_th(th, qd)
        np.testing.assert_allclose(S, -S.T, atol=1e-6)
        # The foot coordinates enter the potential only through y_f: g_5 = m_total * g.
        assert g_th(th)[4] == pytest.approx(robot.total_mass * robot.plane_gravity)
        assert g_th(th)[3] == 0.0
        # SPEC.md: m14 = -(m_s a_s + (m_t + m_b)(a_s + b_s)) cos theta_s.
        s, t, b = robot.shank, robot.thigh, robot.body
        m14 = -(s.mass * s.a + (t.mass + b.mass) * s.length) * np.cos(th[0])
        assert M[0, 3] == pytest.approx(m14, rel=1e-12)
