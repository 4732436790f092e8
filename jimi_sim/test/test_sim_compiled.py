"""The compiled (numba) derivative equals the Pinocchio one, and whole runs agree.

`dynamics: compiled` is the default; Pinocchio (`dynamics: pinocchio`) is the reference.
"""

import numpy as np
import pinocchio as pin
import pytest

from jimi_description.model import build_model
from jimi_description.params import load_robot
from jimi_sim.errors import SimConfigError
from jimi_sim.physics import ContactMode, EventKind, SimConfig, Simulator, compiled


@pytest.fixture(scope='module')
def robot():
    return load_robot('design')


def _pair(robot, **config):
    fast = Simulator(robot, SimConfig(dynamics='compiled', **config))
    reference = Simulator(robot, SimConfig(dynamics='pinocchio', **config))
    return fast, reference


def _random_state(rng):
    x = np.zeros(21)
    x[0:2] = rng.uniform(-0.5, 0.5, 2)
    x[2:5] = rng.uniform(-np.pi, np.pi, 3)
    x[5:10] = rng.normal(0.0, 3.0, 5)  # [m/s, rad/s]
    x[10:16] = rng.normal(0.0, 2.0, 6)  # currents [A], rotor angles [rad], rates [rad/s]
    x[16] = rng.uniform(40.0, 56.0)  # bus [V]
    return x


def test_mass_matrix_and_bias_equal_pinocchio_at_random_states(robot):
    """Kane's M(q), h(q, v) of compiled.py against Pinocchio's crba and rnea (zero accel)."""
    model = build_model(robot).model
    data = model.createData()
    P = compiled.parameters(
        robot,
        joint_friction=(0.0, 0.0),
        actuators=[],
        duty_input=False,
        regeneration=True,
        dry_friction_velocity=0.01,
        v_nominal=48.0,
        bleed_resistance=1.0,
        capacitance=1.0,
        baumgarte_omega=0.0,
    )
    rng = np.random.default_rng(3)
    mats = np.empty((compiled.N_MATS, 5, 5))
    vecs = np.empty((compiled.N_VECS, 5))
    for _ in range(100):
        x = _random_state(rng)
        q, v = x[0:5], x[5:10]
        M, h = np.empty((5, 5)), np.empty(5)
        compiled._mass_bias(x, P, M, h, mats, vecs)
        M_ref = pin.crba(model, data, q)
        M_ref = np.triu(M_ref) + np.triu(M_ref, 1).T
        h_ref = pin.rnea(model, data, q, v, np.zeros(5))
        np.testing.assert_allclose(M, M_ref, rtol=0, atol=1e-13)
        np.testing.assert_allclose(h, h_ref, rtol=1e-12, atol=1e-11)


@pytest.mark.parametrize('actuators', ['ideal', 'hyposea'])
@pytest.mark.parametrize('mode', list(ContactMode))
def test_derivative_equals_pinocchio_in_every_mode(robot, actuators, mode):
    """Whole hybrid derivative (state rates, energy powers, GRF) at random states and inputs,
    with a torso push force and torque, an anchor and a slip direction set."""
    fast, reference = _pair(robot, actuators=actuators)
    rng = np.random.default_rng(int(mode) * 10 + len(actuators))
    for trial in range(40):
        x = _random_state(rng)
        u = list(rng.normal(0.0, 5.0, 2))
        push = tuple(rng.normal(0.0, 20.0, 2)) if trial % 2 else (0.0, 0.0)
        torque = float(rng.normal(0.0, 10.0)) if trial % 4 < 2 else 0.0  # the harness's
        for sim in (fast, reference):
            sim.plant.u = list(u)
            sim.plant.push_force = push
            sim.plant.push_torque = torque
            sim.plant.anchor = (0.05, -0.01)
            sim.plant.slip_dir = -1.0 if trial % 3 else 1.0
        xd, lx, lz = fast.plant.deriv(x, mode)
        xd_ref, lx_ref, lz_ref = reference.plant.deriv(x, mode)
        scale = 1.0 + np.abs(xd_ref)
        assert np.max(np.abs(xd - xd_ref) / scale) < 1e-10, (trial, xd - xd_ref)
        assert lx == pytest.approx(lx_ref, rel=1e-10, abs=1e-9)
        assert lz == pytest.approx(lz_ref, rel=1e-10, abs=1e-9)
        tau, tau_ref = fast.plant.joint_tau, reference.plant.joint_tau
        assert tau == pytest.approx(tau_ref, rel=1e-12, abs=1e-12)


def test_a_drop_is_the_same_trajectory_with_either_backend(robot):
    """1.2 s of a passive HypoSEA drop (touch-down root finding, impact map, a bounce, stance,
    collapse, cone violations): the same events at the same times and the same final state.
    (Driven inputs make the collapse chaotic: round-off then grows, as it would between two
    builds of Pinocchio.)"""
    fast, reference = _pair(robot, actuators='hyposea')
    for sim in (fast, reference):
        sim.reset('drop')
        for _ in range(1200):
            sim.step({'hip': 0.0, 'knee': 0.0})
    kinds = [e.kind for e in fast.events]
    assert kinds.count(EventKind.TOUCHDOWN) >= 2 and EventKind.FRICTION_VIOLATION in kinds
    assert kinds == [e.kind for e in reference.events]
    for e, e_ref in zip(fast.events, reference.events, strict=True):
        assert e.t == pytest.approx(e_ref.t, abs=1e-9)
    np.testing.assert_allclose(fast.x, reference.x, rtol=1e-7, atol=1e-8)
    assert fast.energies().total == pytest.approx(reference.energies().total, rel=1e-9)


def test_unknown_backend_is_refused_with_the_choices(robot):
    with pytest.raises(SimConfigError, match=r"dynamics = 'casadi': allowed \['compiled'"):
        Simulator(robot, SimConfig(dynamics='casadi'))


def test_non_finite_state_is_still_caught_by_the_compiled_check(robot):
    assert compiled.all_finite(np.zeros(21))
    bad = np.zeros(21)
    bad[7] = np.nan
    assert not compiled.all_finite(bad)
    bad[7] = np.inf
    assert not compiled.all_finite(bad)
