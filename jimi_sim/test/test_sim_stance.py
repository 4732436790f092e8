"""Stance: the Lagrange multipliers of (3.34) are the GRF; pushes; terrain steps."""

import math

import numpy as np
import pinocchio as pin
import pytest
from scipy.optimize import brentq

from jimi_common.contact import Contact
from jimi_description.model import build_model, thesis_to_model
from jimi_description.params import load_robot
from jimi_sim.physics import Box, EventKind, SimConfig, SimState, Simulator, TerrainConfig
from jimi_sim.physics.contact import foot_jacobian


@pytest.fixture(scope='module')
def robot():
    return load_robot('design')


def _balanced_standing(robot):
    """A standing posture with the CoM over the foot and the joint torques that hold it."""
    jm = build_model(robot)
    data = jm.new_data()
    m, g = robot.total_mass, robot.plane_gravity

    def com_x(theta_b):
        q = thesis_to_model(0.3, -0.3, theta_b, 0.0, 0.0, robot)
        return pin.centerOfMass(jm.model, data, q)[0]

    theta_b = brentq(com_x, -1.0, 1.0, xtol=1e-15)
    q = thesis_to_model(0.3, -0.3, theta_b, 0.0, 0.0, robot)
    grav = pin.computeGeneralizedGravity(jm.model, data, q)
    J = foot_jacobian(q, robot.shank.length, robot.thigh.length)
    # M qdd + g = tau + J^T lambda with qdd = 0, lambda = (0, m g): the joint rows give tau.
    tau = grav - J.T @ np.array([0.0, m * g])
    assert abs(tau[2]) < 1e-9 and abs(tau[0]) < 1e-9  # nothing acts on the base: balanced
    return q, tau[3], tau[4]


def test_static_standing_is_held_and_the_grf_is_the_weight(robot):
    q, hip, knee = _balanced_standing(robot)
    sim = Simulator(robot, SimConfig(actuators='ideal'))
    sim.reset(SimState(q=tuple(q), contact='stance'))
    for _ in range(200):
        sim.step({'hip': hip, 'knee': knee})
    assert np.max(np.abs(sim.v)) < 1e-6
    fx, fz = sim.grf
    assert fx == pytest.approx(0.0, abs=1e-6)
    assert fz == pytest.approx(robot.total_mass * robot.plane_gravity, rel=1e-9)
    state = sim.robot_state()
    assert state.contact == Contact.STANCE and state.grf_z == pytest.approx(fz)


def test_grf_equals_the_rate_of_change_of_the_linear_momentum(robot):
    """m dv_com/dt = F + m g: the multipliers are the physical ground force (3.35)."""
    q, hip, knee = _balanced_standing(robot)
    sim = Simulator(robot, SimConfig(actuators='ideal'))
    sim.reset(SimState(q=tuple(q), contact='stance'))
    m, g, dt = robot.total_mass, robot.plane_gravity, sim.config.dt
    checked = 0
    u = {'hip': hip, 'knee': knee}
    for k in range(150):
        if k % 10 == 0:  # torques held over blocks: the GRF before a step uses the same input
            u = {'hip': hip + 8.0 * math.sin(0.5 * k), 'knee': knee - 6.0 * math.sin(0.3 * k)}
            sim.step(u)
            continue
        s0, f0 = sim.robot_state(), sim.grf
        sim.step(u)
        if not sim.in_contact:
            break
        s1, f1 = sim.robot_state(), sim.grf
        fx_mean, fz_mean = (f0[0] + f1[0]) / 2, (f0[1] + f1[1]) / 2  # trapezoid: O(dt^2)
        assert (s1.p_cz - s0.p_cz) / dt == pytest.approx(fz_mean - m * g, abs=1e-2)
        assert (s1.p_cx - s0.p_cx) / dt == pytest.approx(fx_mean, abs=1e-2)
        checked += 1
    assert checked > 100
    assert abs(f1[0]) > 1.0  # the test really moved the robot (a horizontal force appeared)


def test_an_impulse_push_changes_the_momenta_by_the_impulse(robot):
    sim = Simulator(robot, SimConfig(joint_friction=False))
    q = thesis_to_model(0.3, -0.3, 0.2, 0.0, 20.0, robot)
    sim.reset(SimState(q=tuple(q)))
    before = sim.robot_state()
    sim.push(5.0, 3.0)  # [N s] on the torso CoM
    sim.step({'hip': 0.0, 'knee': 0.0})
    after = sim.robot_state()
    m, g, dt = robot.total_mass, robot.plane_gravity, sim.config.dt
    assert after.p_cx - before.p_cx == pytest.approx(5.0, abs=1e-9)
    assert after.p_cz - before.p_cz == pytest.approx(3.0 - m * g * dt, abs=1e-9)
    # angular momentum about the CoM changes by (r_torso - r_com) x P, thesis CCW positive
    jm = build_model(robot)
    data = jm.new_data()
    pin.framesForwardKinematics(jm.model, data, q)
    torso = data.oMf[jm.body_com_frame].translation
    dx, dz = torso[0] - before.com_x, torso[2] - before.com_z
    # CCW in the x-z drawing (x right, z up): L = dx P_z - dz P_x
    assert after.l_c - before.l_c == pytest.approx(dx * 3.0 - dz * 5.0, abs=1e-6)
    assert any(e.kind == EventKind.PUSH for e in sim.events)
    assert sim.energies().external_work > 0.0


def test_touchdown_on_a_box_and_a_foot_caught_by_its_side(robot):
    terrain = TerrainConfig((Box(0.5, 2.0, 0.15),))
    sim = Simulator(robot, SimConfig(terrain=terrain))
    q = thesis_to_model(0.3, -0.3, -0.12, 1.0, 0.35, robot)
    sim.reset(SimState(q=tuple(q)))
    while not sim.events:
        sim.step({'hip': 0.0, 'knee': 0.0})
    td = sim.events[0]
    assert td.kind == EventKind.TOUCHDOWN and td.foot_z == pytest.approx(0.15, abs=1e-12)
    assert td.t == pytest.approx(math.sqrt(2 * 0.2 / robot.plane_gravity), abs=1e-10)
    side = Simulator(robot, SimConfig(terrain=terrain))
    q = thesis_to_model(0.0, 0.0, 0.0, 0.3, 0.1, robot)
    side.reset(SimState(q=tuple(q), v=(2.0, 0.0, 0.0, 0.0, 0.0)))
    while not side.events:
        side.step({'hip': 0.0, 'knee': 0.0})
    kinds = [e.kind for e in side.events]
    assert EventKind.WALL_COLLISION in kinds
    wall = next(e for e in side.events if e.kind == EventKind.WALL_COLLISION)
    assert wall.foot_x == pytest.approx(0.5, abs=1e-9) and wall.foot_z < 0.15


@pytest.mark.parametrize('friction_slip', [False, True])
def test_a_collapsing_passive_robot_runs_on_and_keeps_its_energy_books(robot, friction_slip):
    """Zero torques: the robot falls over, whirls and bounces (grazing contacts, stick-slip at
    the cone edge). The run must not stop, and every joule must stay accounted for."""
    sim = Simulator(robot, SimConfig(actuators='ideal', friction_slip=friction_slip))
    sim.reset('hop_apex')
    e0 = sim.energies()
    for _ in range(3000):
        sim.step({'hip': 0.0, 'knee': 0.0})
        assert sim.foot_position()[1] > -1e-6  # never through the floor
    e1 = sim.energies()
    kinds = {e.kind for e in sim.events}
    assert {EventKind.TOUCHDOWN, EventKind.LIFTOFF} <= kinds
    lost = e0.total - e1.total
    assert lost > 10.0
    assert e1.balance - e0.balance == pytest.approx(0.0, abs=2e-3 * lost)
    assert sim.zeno_steps == sum(e.kind == EventKind.ZENO for e in sim.events)
    # Only the foot collides (as in the thesis): the collapsed robot's hip or knee ends up
    # below the floor, which is reported once as a fall.
    falls = [e for e in sim.events if e.kind == EventKind.FALL]
    assert sim.fallen and len(falls) == 1 and 'below ground' in falls[0].detail
