"""The compiled planar kinematics and dynamics equal Pinocchio's on random states."""

import numpy as np
import pinocchio as pin
import pytest

from jimi_description import planar
from jimi_description.model import build_model
from jimi_description.params import load_robot

XZ = [0, 2]
LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def _states(n: int, seed: int):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        q = np.array([rng.normal(0, 1), rng.normal(0.8, 0.3), *rng.uniform(-3.0, 3.0, 3)])
        yield q, rng.normal(0.0, 3.0, 5)


@pytest.mark.parametrize('robot_name', ['design', 'as_built'])
def test_every_quantity_equals_pinocchio(robot_name):
    robot = load_robot(robot_name)
    jimi = build_model(robot)
    model, data = jimi.model, jimi.model.createData()
    fast = planar.Planar(robot)
    assert fast.mass == pytest.approx(pin.computeTotalMass(model), rel=1e-14)
    for q, v in _states(50, seed=3):
        out = fast.evaluate(q, v)
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        np.testing.assert_allclose(planar.mass_matrix(out), M, rtol=1e-12, atol=1e-12)
        nle = pin.nonLinearEffects(model, data, q, v)
        np.testing.assert_allclose(planar.block(out, planar.O_NLE, 5), nle, atol=1e-10)

        pin.forwardKinematics(model, data, q, v, np.zeros(5))
        pin.updateFramePlacements(model, data)
        pin.computeJointJacobians(model, data, q)
        foot = jimi.foot_frame
        J_foot = pin.getFrameJacobian(model, data, foot, LWA)[XZ, :]
        np.testing.assert_allclose(
            planar.block(out, planar.O_FOOT, 2), data.oMf[foot].translation[XZ], atol=1e-12
        )
        np.testing.assert_allclose(planar.block(out, planar.O_J_FOOT, 2, 5), J_foot, atol=1e-12)
        np.testing.assert_allclose(planar.block(out, planar.O_FOOT_VEL, 2), J_foot @ v, atol=1e-11)
        drift = pin.getFrameClassicalAcceleration(model, data, foot, LWA).linear[XZ]
        np.testing.assert_allclose(planar.block(out, planar.O_JDV_FOOT, 2), drift, atol=1e-10)
        for k, frame in enumerate(('body_com', 'thigh_com', 'shank_com')):
            where = data.oMf[model.getFrameId(frame)].translation[XZ]
            np.testing.assert_allclose(out[planar.O_LINK_COM + 2 * k :][:2], where, atol=1e-12)

        pin.centerOfMass(model, data, q, v, np.zeros(5))
        np.testing.assert_allclose(planar.block(out, planar.O_COM, 2), data.com[0][XZ], atol=1e-12)
        np.testing.assert_allclose(
            planar.block(out, planar.O_COM_VEL, 2), data.vcom[0][XZ], atol=1e-11
        )
        np.testing.assert_allclose(
            planar.block(out, planar.O_JDV_COM, 2), data.acom[0][XZ], atol=1e-10
        )
        J_com = pin.jacobianCenterOfMass(model, data, q, False)[XZ, :]
        np.testing.assert_allclose(planar.block(out, planar.O_J_COM, 2, 5), J_com, atol=1e-12)
        A_g = pin.computeCentroidalMap(model, data, q)[[0, 2, 4], :]
        np.testing.assert_allclose(planar.block(out, planar.O_A_G, 3, 5), A_g, atol=1e-11)
        hg = pin.computeCentroidalMomentum(model, data, q, v)
        assert out[planar.O_L_C] == pytest.approx(-hg.angular[1], abs=1e-11)

        r, J_leg = fast.leg(q)
        np.testing.assert_allclose(r, data.oMf[foot].translation[XZ] - data.com[0][XZ], atol=1e-12)
        np.testing.assert_allclose(J_leg, J_foot - J_com, atol=1e-12)


def test_the_mass_matrix_is_the_kinetic_energy_and_gravity_the_potential_gradient():
    # Independent of Pinocchio: 1/2 v' M v is the links' kinetic energy from finite
    # differences of their positions, and nle(q, 0) is the gradient of m g z_com.
    robot = load_robot('design')
    fast = planar.Planar(robot)
    links = (robot.body, robot.thigh, robot.shank)
    h = 1e-6
    for q, v in _states(10, seed=5):
        before, after = fast.evaluate(q - h * v, v), fast.evaluate(q + h * v, v)
        kinetic = 0.0
        for k, link in enumerate(links):
            i = planar.O_LINK_COM + 2 * k
            vel = (after[i : i + 2] - before[i : i + 2]) / (2 * h)
            w = v[2] + (v[3] if k > 0 else 0.0) + (v[4] if k > 1 else 0.0)
            kinetic += 0.5 * link.mass * float(vel @ vel) + 0.5 * link.inertia * w * w
        M = planar.mass_matrix(fast.evaluate(q, v))
        assert 0.5 * v @ M @ v == pytest.approx(kinetic, rel=1e-7)
        grad = np.zeros(5)
        for a in range(5):
            dq = np.zeros(5)
            dq[a] = h
            up = fast.evaluate(q + dq, np.zeros(5))[planar.O_COM + 1]
            down = fast.evaluate(q - dq, np.zeros(5))[planar.O_COM + 1]
            grad[a] = fast.mass * robot.plane_gravity * (up - down) / (2 * h)
        np.testing.assert_allclose(
            planar.block(fast.evaluate(q, np.zeros(5)), planar.O_NLE, 5), grad, atol=1e-6
        )
