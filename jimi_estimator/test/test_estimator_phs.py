"""Port-Hamiltonian HypoSEA model (6.33-6.56): structure, power balance, thesis equations."""

from dataclasses import replace

from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest

from jimi_description.hyposea import spring_torque
from jimi_description.params import load_robot
from jimi_estimator.errors import EstimatorParameterError
from jimi_estimator.phs import HypoSeaModel, with_parameters

V2 = load_robot('as_built').actuators['knee']
V1 = replace(V2, version='v1', G_je=10.0 / 7.0, K_e=V2.K_e / 2.0)

finite = st.floats(-1.0, 1.0)


@pytest.mark.parametrize('p', [V1, V2], ids=['v1', 'v2'])
def test_structure_split_is_skew_plus_dissipative(p):
    m = HypoSeaModel(p)
    np.testing.assert_allclose(m.A_01, -m.A_01.T, atol=0.0)
    np.testing.assert_allclose(m.A_R, m.A_R.T, atol=0.0)
    assert np.max(np.linalg.eigvalsh(m.A_R)) <= 1e-15
    # The friction coupling is off-diagonal (symmetric), not part of the skew block.
    assert m.A_R[1, 2] == pytest.approx(p.b_e * p.G_je / p.G_er)
    assert m.A_R[2, 1] == m.A_R[1, 2]
    assert m.A_R[1, 1] == pytest.approx(-(p.b_r + p.b_e / p.G_er**2))
    assert m.A_R[2, 2] == pytest.approx(-(p.b_j + p.b_e * p.G_je**2))


@pytest.mark.parametrize('p', [V1, V2], ids=['v1', 'v2'])
@settings(max_examples=60, deadline=None)
@given(st.lists(finite, min_size=4, max_size=4), st.floats(-48, 48), st.floats(-50, 50))
def test_power_balance_closes_exactly(p, psi_unit, v_a, tau_ext):
    m = HypoSeaModel(p)
    psi = np.array(psi_unit) * np.array([10.0, 300.0, 10.0, 60.0])
    assert psi @ m.A_01 @ psi == pytest.approx(0.0, abs=1e-9 * (1 + np.abs(psi).max() ** 2))
    diss = m.dissipation(psi)
    w_e = psi[1] / p.G_er - p.G_je * psi[2]
    expected = -(p.R_m * psi[0] ** 2 + p.b_r * psi[1] ** 2 + p.b_j * psi[2] ** 2 + p.b_e * w_e**2)
    assert diss == pytest.approx(expected, rel=1e-12, abs=1e-12)
    assert diss <= 1e-12


@pytest.mark.parametrize('p', [V1, V2], ids=['v1', 'v2'])
def test_dynamics_match_component_equations(p):
    """xdot from the matrices equals the junction equations 6.41, 6.44, 6.48, 6.52 (with the
    sign of the b_e coupling as in 6.50)."""
    m = HypoSeaModel(p)
    rng = np.random.default_rng(3)
    for _ in range(20):
        x = rng.normal(size=4) * [0.01, 0.02, 0.05, 0.5]
        u = rng.normal(size=2) * [20.0, 10.0]
        i, w_r, w_j = x[0] / p.L_m, x[1] / p.I_r, x[2] / p.I_j
        tau_ee = float(spring_torque(x[3], p))
        w_e = w_r / p.G_er - p.G_je * w_j
        tau_e = tau_ee + p.b_e * w_e
        expected = [
            u[0] - p.R_m * i - p.K_T * w_r,
            p.K_T * i - p.b_r * w_r - tau_e / p.G_er,
            p.G_je * tau_e - p.b_j * w_j - u[1],
            w_e,
        ]
        np.testing.assert_allclose(m.derivative(x, u), expected, rtol=1e-12, atol=1e-9)
        # (6.50) explicitly: +b_e G_je / (G_er I_j) h_j in the h_r row.
        coeff = m.jacobian(x)[1, 2]
        assert coeff == pytest.approx(p.b_e * p.G_je / (p.G_er * p.I_j))


def test_jacobian_matches_finite_differences():
    m = HypoSeaModel(V2)
    rng = np.random.default_rng(7)
    for _ in range(10):
        x = rng.normal(size=4) * [0.01, 0.02, 0.05, 0.8]
        u = np.array([12.0, -3.0])
        J = m.jacobian(x)
        eps = np.array([1e-7, 1e-7, 1e-7, 1e-7])
        numeric = np.column_stack(
            [
                (m.derivative(x + e, u) - m.derivative(x - e, u)) / (2 * e.sum())
                for e in np.diag(eps)
            ]
        )
        np.testing.assert_allclose(J, numeric, rtol=1e-5, atol=1e-3)


def test_hamiltonian_rate_equals_port_power_along_trajectory():
    """Integrate the model; dH/dt = v_a i_m - tau_ext w_j + psi^T A_R psi, and the energy
    budget closes to integration accuracy over 0.5 s."""
    m = HypoSeaModel(V2)
    x = np.array([0.0, 0.0, 0.0, 0.3])
    dt = 5e-5
    supplied = 0.0
    h0 = m.hamiltonian(x)

    def u_of(t):
        return np.array([10.0 * np.sin(20 * t), 2.0 * np.cos(7 * t)])

    def budget_rate(x, t):
        psi = m.efforts(x)
        u = u_of(t)
        return u[0] * psi[0] - u[1] * psi[2] + m.dissipation(psi)

    for k in range(10000):
        t = k * dt
        k1 = m.derivative(x, u_of(t))
        k2 = m.derivative(x + dt / 2 * k1, u_of(t + dt / 2))
        k3 = m.derivative(x + dt / 2 * k2, u_of(t + dt / 2))
        k4 = m.derivative(x + dt * k3, u_of(t + dt))
        r1 = budget_rate(x, t)
        r2 = budget_rate(x + dt / 2 * k1, t + dt / 2)
        r3 = budget_rate(x + dt / 2 * k2, t + dt / 2)
        r4 = budget_rate(x + dt * k3, t + dt)
        supplied += dt / 6 * (r1 + 2 * r2 + 2 * r3 + r4)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    assert abs(m.hamiltonian(x) - h0) > 0.01  # something happened
    assert m.hamiltonian(x) - h0 == pytest.approx(supplied, abs=1e-6)


def test_model_power_flows_have_zero_unmodelled_power():
    m = HypoSeaModel(V2)
    flows = m.model_power_flows(np.array([0.005, 0.01, -0.02, 0.4]), np.array([24.0, 5.0]))
    assert flows.unmodelled == pytest.approx(0.0, abs=1e-9)
    assert flows.resistance > 0 and flows.electrical != 0


def test_bad_parameters_are_refused_with_name_and_range():
    with pytest.raises(EstimatorParameterError, match=r'R_m = -1.0 is out of range'):
        HypoSeaModel(replace(V2, R_m=-1.0))
    with pytest.raises(EstimatorParameterError, match=r'unknown parameter'):
        with_parameters(V2, {'R_x': 1.0})


def test_power_flows_posterior_expectation_adds_covariances():
    """With a [psi, tau_ext] covariance the bilinear flows are E[a b] = a b + cov(a, b)."""
    m = HypoSeaModel(V2)
    psi = np.array([3.0, 100.0, 2.0, 20.0])
    u = np.array([24.0, 5.0])
    rates = np.zeros(4)
    rng = np.random.default_rng(4)
    L = rng.normal(size=(5, 5))
    cov = L @ L.T * 0.01
    plain = m.power_flows(psi, u, rates)
    post = m.power_flows(psi, u, rates, cov)
    assert post.resistance - plain.resistance == pytest.approx(V2.R_m * cov[0, 0])
    assert post.electromechanical - plain.electromechanical == pytest.approx(V2.K_T * cov[0, 1])
    assert post.external - plain.external == pytest.approx(cov[4, 2])
    c = m.c_e
    assert post.differential_friction - plain.differential_friction == pytest.approx(
        V2.b_e * c @ cov[:4, :4] @ c
    )
    # Monte Carlo: the expectation of the sampled flows matches
    samples = rng.multivariate_normal(np.append(psi, u[1]), cov, size=200000)
    mc = np.mean(V2.R_m * samples[:, 0] ** 2)
    assert post.resistance == pytest.approx(mc, rel=2e-3)
