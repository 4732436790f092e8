"""Free flight without torques or friction: energy and centroidal momenta (thesis 3.4.2)."""

from dataclasses import replace

import numpy as np
import pytest

from jimi_description.params import load_robot
from jimi_sim.errors import SimConfigError
from jimi_sim.physics import SimConfig, SimState, Simulator


@pytest.fixture(scope='module')
def robot():
    return load_robot('design')


def _spinning_state(robot, seed):
    rng = np.random.default_rng(seed)
    q = (0.0, 30.0, *rng.uniform(-1.0, 1.0, 3))  # high above the ground: no contact
    v = (*rng.uniform(-1.0, 1.0, 2), *rng.uniform(-3.0, 3.0, 3))
    return SimState(q=q, v=v, contact='flight')


@pytest.mark.parametrize('seed', [1, 2, 3])
def test_energy_change_per_step_is_below_1e9_joule(robot, seed):
    sim = Simulator(robot, SimConfig(dt=1e-3, joint_friction=False))
    sim.reset(_spinning_state(robot, seed))
    energy = [sim.energies().total]
    for _ in range(1000):
        sim.step({'hip': 0.0, 'knee': 0.0})
        energy.append(sim.energies().total)
    steps = np.abs(np.diff(energy))
    assert steps.max() <= 1e-9, f'largest energy change per step {steps.max():.3e} J'
    assert not sim.in_contact and sim.events == ()


def test_centroidal_momenta_are_ballistic(robot):
    sim = Simulator(robot, SimConfig(dt=1e-3, joint_friction=False))
    sim.reset(_spinning_state(robot, 7))
    m, g = robot.total_mass, robot.plane_gravity
    s0 = sim.robot_state()
    for _ in range(500):
        sim.step({'hip': 0.0, 'knee': 0.0})
    s1 = sim.robot_state()
    assert s1.p_cx == pytest.approx(s0.p_cx, abs=1e-9)
    assert s1.p_cz == pytest.approx(s0.p_cz - m * g * sim.t, abs=1e-9)
    assert s1.l_c == pytest.approx(s0.l_c, abs=1e-9)
    assert abs(s0.l_c) > 0.1  # the test state really spins
    # The CoM follows the parabola whatever the links do.
    assert s1.com_z == pytest.approx(s0.com_z + s0.com_z_rate * sim.t - g * sim.t**2 / 2, abs=1e-9)
    assert s1.com_x == pytest.approx(s0.com_x + s0.com_x_rate * sim.t, abs=1e-9)


def test_internal_torques_do_not_change_the_momenta_but_do_work(robot):
    """Joint torques are internal: p_c and L_c stay ballistic; the energy grows by their work."""
    sim = Simulator(robot, SimConfig(dt=1e-3, joint_friction=False))
    sim.reset(_spinning_state(robot, 11))
    s0, e0 = sim.robot_state(), sim.energies()
    for k in range(400):
        sim.step({'hip': 3.0 * np.sin(0.02 * k), 'knee': -2.0})
    s1, e1 = sim.robot_state(), sim.energies()
    assert s1.p_cx == pytest.approx(s0.p_cx, abs=1e-8)
    assert s1.l_c == pytest.approx(s0.l_c, abs=1e-8)
    assert e1.work_in != pytest.approx(0.0, abs=1e-3)
    assert e1.total - e0.total == pytest.approx(e1.work_in, abs=1e-7)


def test_a_tilted_plane_scales_gravity_by_cos_tilt(robot):
    """The backboard leans by theta_B (7.2): gravity in the robot's plane is g cos(theta_B)."""
    tilt = 0.267
    sim = Simulator(robot, SimConfig(joint_friction=False, plane_tilt=tilt))
    sim.reset(_spinning_state(robot, 4))
    s0 = sim.robot_state()
    for _ in range(200):
        sim.step({'hip': 0.0, 'knee': 0.0})
    slope = (sim.robot_state().p_cz - s0.p_cz) / sim.t
    assert slope == pytest.approx(-robot.total_mass * robot.gravity * np.cos(tilt), rel=1e-9)
    again = sim.with_config(plane_tilt=tilt)  # not applied twice
    assert again.robot.plane_gravity == pytest.approx(robot.gravity * np.cos(tilt))


def test_the_simulated_plane_is_the_descriptions_unless_told_otherwise():
    """as_built carries theta_B = pi/2 - acos(37/140); the simulator's plane_tilt overrides it."""
    built = load_robot('as_built')
    assert built.plane_tilt == pytest.approx(np.pi / 2 - np.arccos(37 / 140), abs=1e-4)
    slopes = {}
    for name, config in (('described', SimConfig()), ('vertical', SimConfig(plane_tilt=0.0))):
        sim = Simulator(built, replace(config, joint_friction=False))
        sim.reset(_spinning_state(built, 4))
        p0 = sim.robot_state().p_cz
        for _ in range(200):
            sim.step({'hip': 0.0, 'knee': 0.0})
        slopes[name] = (sim.robot_state().p_cz - p0) / sim.t
    weight = built.total_mass * built.gravity
    assert slopes['described'] == pytest.approx(-weight * np.cos(built.plane_tilt), rel=1e-9)
    assert slopes['vertical'] == pytest.approx(-weight, rel=1e-9)
    with pytest.raises(SimConfigError, match=r'plane_tilt = -0\.5: allowed'):
        SimConfig(plane_tilt=-0.5).validate()
