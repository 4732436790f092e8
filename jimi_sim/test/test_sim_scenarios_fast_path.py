"""The controller's compiled 1 kHz path equals its Pinocchio reference on a recorded run.

A hopping run of the reference controller on jimi_sim is recorded (the state it was given at
every step and the torques it answered); the compiled controller, fed the same states, must
answer the same torques (1e-9 relative) and the same status at every step, stance QP included.
"""

import numpy as np
import pytest

from jimi_control.controller import CentroidalController, Safety
from jimi_control.dynamics import RobotDynamics
from jimi_control.gains import offline_gains
from jimi_control.phase import Phase
from jimi_control.stance_qp import StanceQP, StanceTargets, build_qp
from jimi_description.params import load_robot
from jimi_sim.sim_plant import JimiSimPlant


@pytest.fixture(scope='module')
def recorded():
    robot = load_robot('design')
    plant = JimiSimPlant(robot)
    ref = CentroidalController(robot, offline_gains(), backend='pinocchio')
    ref.arm(True)
    steps = []
    for _ in range(1500):  # 1.5 s: the drop, three stances and flights
        state = plant.state()
        tau, status = ref.step(plant.t, state)
        assert status.safety_state == Safety.ARMED
        steps.append((plant.t, state, tau.copy(), status.phase, status.qp_status))
        plant.apply(tau, 1e-3)
    assert ref.status.hop_count >= 2
    return robot, steps


def test_compiled_controller_answers_the_references_torques(recorded):
    robot, steps = recorded
    fast = CentroidalController(robot, offline_gains(), backend='compiled')
    fast.arm(True)
    stance_steps = 0
    for t, state, tau_ref, phase, qp_status in steps:
        tau, status = fast.step(t, state)
        np.testing.assert_allclose(tau, tau_ref, rtol=1e-9, atol=1e-9)
        assert (status.phase, status.qp_status) == (phase, qp_status)
        stance_steps += status.phase == Phase.STANCE
    assert stance_steps > 300  # the QP path was compared, not only the flight


def test_compiled_qp_vectors_equal_the_dense_build():
    robot = load_robot('design')
    dyn = RobotDynamics(robot)
    rng = np.random.default_rng(4)
    for _ in range(20):
        q = np.array([0.0, 0.7, *rng.uniform(-0.5, 0.5, 2), rng.uniform(-1.5, -0.5)])
        snap = dyn.snapshot(q, rng.normal(0.0, 1.0, 5))
        targets = StanceTargets(
            grf_z=rng.uniform(0, 400), com_torque=rng.normal(0, 20), mu=0.6,
            torque_limit=np.array([60.0, 70.0]), w_torque_rate=rng.uniform(0, 1e-3),
            tau_previous=rng.normal(0, 30, 2),
        )  # fmt: skip
        ref_qp, fast_qp = StanceQP(1.0), StanceQP(1.0)
        a = ref_qp.solve_qp(build_qp(snap, targets))
        b = fast_qp.solve_snapshot(snap, targets)
        dense = build_qp(snap, targets)
        np.testing.assert_allclose(fast_qp._Px, ref_qp._P.values(np.triu(dense.P)), rtol=1e-15)
        np.testing.assert_allclose(fast_qp._Ax, ref_qp._A.values(dense.A), rtol=1e-15)
        np.testing.assert_allclose(fast_qp._qv, dense.q, rtol=1e-15)
        np.testing.assert_allclose(fast_qp._lower, np.maximum(dense.lower, -1e30), rtol=1e-15)
        np.testing.assert_allclose(fast_qp._upper, dense.upper, rtol=1e-15)
        assert a.status == b.status
        np.testing.assert_allclose(b.tau, a.tau, rtol=1e-12, atol=1e-12)


def test_compiled_controller_equals_the_reference_on_the_hyposea_gait():
    # The HypoSEA gait flies in joint space: the compiled flight IK is compared too.
    robot = load_robot('design')
    plant = JimiSimPlant(robot, actuators='hyposea')
    gains = offline_gains(hyposea=True)
    ref = CentroidalController(robot, gains, backend='pinocchio')
    fast = CentroidalController(robot, gains, backend='compiled')
    ref.arm(True)
    fast.arm(True)
    flight_steps = 0
    for _ in range(1200):
        state = plant.state()
        tau_ref, status = ref.step(plant.t, state)
        tau, fast_status = fast.step(plant.t, state)
        np.testing.assert_allclose(tau, tau_ref, rtol=1e-9, atol=1e-9)
        assert fast_status.phase == status.phase
        flight_steps += status.phase == Phase.FLIGHT
        plant.apply(tau_ref, 1e-3)
    assert ref.status.hop_count >= 1 and flight_steps > 200
