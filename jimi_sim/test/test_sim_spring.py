"""The simulated HypoSEA spring: torque curve (4.4), stored energy (4.8), gearing (4.31)."""

import math

import numpy as np
import pytest

from jimi_description.params import load_robot
from jimi_sim.physics import SimConfig, SimState, Simulator


@pytest.fixture(scope='module')
def sim():
    robot = load_robot('design')
    s = Simulator(robot, SimConfig(actuators='hyposea', joint_friction=False))
    s.reset('standing')
    return s


def _set_deflection(sim, name, theta_e):
    """Hold the robot still, the rotor of `name` turned to deflect its spring by theta_e [rad],
    the other spring relaxed."""
    base = sim.state()
    acts = {}
    for k, n in enumerate(('hip', 'knee')):
        p = sim.robot.actuators[n]
        th_e = theta_e if n == name else 0.0
        acts[n] = (0.0, p.G_er * (p.G_je * base.q[3 + k] + th_e), 0.0)  # (4.31) inverted
    sim.reset(SimState(base.q, (0.0,) * 5, 'stance', acts))


@pytest.mark.parametrize('name', ['hip', 'knee'])
def test_joint_torque_follows_the_hypocycloid_law(sim, name):
    p = sim.robot.actuators[name]
    for theta_e in np.linspace(-1.8, 1.8, 19):
        _set_deflection(sim, name, theta_e)
        truth = sim.actuator_truth(name)
        assert truth.spring_deflection == pytest.approx(theta_e, abs=1e-12)
        # (4.4) written out: tau = K_e 2 r sin(th) (2 r (1 - cos th) + l_p), tau_j = G_je tau_e
        expected = (
            p.K_e * 2 * p.r * math.sin(theta_e) * (2 * p.r * (1 - math.cos(theta_e)) + p.l_p)
        )
        assert truth.spring_torque == pytest.approx(expected, rel=1e-12, abs=1e-12)
        assert truth.joint_torque == pytest.approx(p.G_je * expected, rel=1e-12, abs=1e-12)


def test_stored_energy_is_the_integral_of_the_torque(sim):
    p = sim.robot.actuators['knee']
    thetas = np.linspace(0.0, 1.8, 3601)
    torques = []
    for theta_e in thetas:
        _set_deflection(sim, 'knee', theta_e)
        torques.append(sim.actuator_truth('knee').spring_torque)
    work = np.concatenate(
        [[0.0], np.cumsum(np.diff(thetas) * (np.array(torques[1:]) + torques[:-1]) / 2)]
    )
    for idx in (900, 1800, 3600):
        _set_deflection(sim, 'knee', thetas[idx])
        stored = sim.energies().spring
        assert stored == pytest.approx(work[idx], rel=1e-6)
    # (4.8) closed form: K_e/2 ((l_d + l_p)^2 - l_p^2), l_d = 2 r (1 - cos th)
    l_d = 2 * p.r * (1 - math.cos(1.8))
    assert stored == pytest.approx(p.K_e / 2 * ((l_d + p.l_p) ** 2 - p.l_p**2), rel=1e-12)
    # incremental stiffness at zero deflection 2 K_e l_p r ~ 75 N m/rad (4.8.1)
    assert (torques[1] - torques[0]) / (thetas[1] - thetas[0]) == pytest.approx(
        2 * p.K_e * p.l_p * p.r, rel=1e-3
    )


def test_hyposea_v1_gearing_scales_joint_torque_and_angle_by_g_je():
    """v1 (G_je = 10/7, Table 4.1): tau_j = G_je tau_ee (4.19), theta_j = (theta_r / G_er -
    theta_e) / G_je (4.31); its spring is the v1 one (K_e 10.09 N/mm)."""
    robot = load_robot('design_v1')
    p = robot.actuators['knee']
    assert p.version == 'v1' and p.G_je == pytest.approx(10 / 7) and p.K_e == 10090.0
    s = Simulator(robot, SimConfig(actuators='hyposea', joint_friction=False))
    s.reset('standing')
    _set_deflection(s, 'knee', 0.8)
    truth = s.actuator_truth('knee')
    expected = p.K_e * 2 * p.r * math.sin(0.8) * (2 * p.r * (1 - math.cos(0.8)) + p.l_p)
    assert truth.spring_torque == pytest.approx(expected, rel=1e-12)
    assert truth.joint_torque == pytest.approx(10 / 7 * expected, rel=1e-9)
    expected_angle = (truth.rotor_angle / p.G_er - truth.spring_deflection) / p.G_je
    assert truth.joint_angle == pytest.approx(expected_angle, abs=1e-12)
    # The joint sees the spring through G_je both ways (torque and deflection rate): with a
    # wrong factor on either side the energy books would not close.
    e0 = s.energies()
    for _ in range(300):
        s.step({'hip': 0.0, 'knee': 0.0})
    e1 = s.energies()
    assert abs(e1.spring - e0.spring) > 1.0  # the spring really worked
    assert e1.balance - e0.balance == pytest.approx(0.0, abs=1e-4 * (1 + e1.dissipated))
