"""The compiled robot state estimator equals its numpy/Pinocchio reference on a recorded run.

A hopping run of jimi_sim (controller on ground truth) is recorded as the estimator's inputs:
quantized joint samples with their torques and noisy, late Vicon poses, with the torso
occluded for a while (a body switch). Both backends, fed the same inputs, must give the same
state after every joint sample (1e-9 relative), contact decisions and flags included.
"""

import math

import numpy as np
import pinocchio as pin
import pytest

from jimi_control.controller import CentroidalController
from jimi_control.gains import offline_gains
from jimi_description.params import load_robot
from jimi_estimator.errors import EstimatorParameterError
from jimi_estimator.robot_state import (
    CONTACT_STANCE,
    RobotStateEstimator,
    StateConfig,
    pose_from_quaternion,
)
from jimi_sim.physics import SensorConfig
from jimi_sim.physics.sensors import SensorSuite
from jimi_sim.sim_plant import JimiSimPlant

ROBOT = load_robot('design')


@pytest.fixture(scope='module')
def inputs():
    plant = JimiSimPlant(ROBOT)
    config = SensorConfig(enabled=True, occlusions={'body': ((0.6, 0.9),)})
    sensors = SensorSuite(plant.sim, config, seed=3)
    sensors.reset()
    controller = CentroidalController(ROBOT, offline_gains())
    controller.arm(True)
    events = []
    for _ in range(1600):
        for reading in sensors.vicon():
            if not reading.occluded:
                quat = pin.Quaternion(reading.rotation).coeffs()
                events.append(
                    ('pose', (reading.body, reading.capture_time, reading.position, quat))
                )
        hip, knee = sensors.status('hip'), sensors.status('knee')
        assert hip is not None and knee is not None
        torques = np.array([hip.joint_torque, knee.joint_torque])
        events.append(('joints', (plant.t, hip.joint_angle, knee.joint_angle, torques)))
        tau, _ = controller.step(plant.t, plant.state())
        plant.apply(tau, 1e-3)
    assert controller.status.hop_count >= 2
    return events


def _run(events, backend):
    est = RobotStateEstimator(ROBOT, StateConfig(joint_accel_std=10.0, backend=backend))
    out = []
    for kind, data in events:
        if kind == 'pose':
            est.add_pose(pose_from_quaternion(*data))
            continue
        t, hip, knee, torques = data
        est.add_joints(t, hip, knee, None, torques)
        out.append(est.estimate(t + 1e-3))
    return est, out


def test_compiled_estimator_equals_the_reference_on_a_recorded_run(inputs):
    ref_est, ref = _run(inputs, 'pinocchio')
    fast_est, fast = _run(inputs, 'compiled')
    assert ref_est.switches >= 1  # the occlusion made it switch bodies
    compared = stances = 0
    for a, b in zip(fast, ref, strict=True):
        assert (a is None) == (b is None)
        if a is None:
            continue
        compared += 1
        stances += a.contact == CONTACT_STANCE
        assert (a.contact, a.status_flags, a.source_body) == (
            b.contact,
            b.status_flags,
            b.source_body,
        )
        for name in ('q', 'v', 'thesis_q', 'thesis_v', 'com', 'com_rate', 'p_c'):
            np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=1e-9, atol=1e-9)
        for name in ('l_c', 'leg_angle', 'leg_length', 'leg_angle_rate', 'leg_length_rate'):
            assert getattr(a, name) == pytest.approx(getattr(b, name), rel=1e-9, abs=1e-9)
        np.testing.assert_allclose(a.grf, b.grf, rtol=1e-9, atol=1e-7)
    assert compared > 1500 and stances > 200
    np.testing.assert_allclose(fast_est._ekf.P, ref_est._ekf.P, rtol=1e-9, atol=1e-12)


def test_pose_angle_from_the_quaternion_is_pinocchios():
    rng = np.random.default_rng(2)
    for _ in range(20):
        quat = pin.Quaternion(pin.exp3(rng.normal(0, 1.5, 3))).coeffs()
        R = pin.Quaternion(quat).toRotationMatrix()
        pose = pose_from_quaternion('thigh', 0.0, np.zeros(3), quat * 3.0)  # not normalized
        assert pose.theta == pytest.approx(math.atan2(-R[0, 2], R[2, 2]), abs=1e-12)


def test_unknown_backend_is_refused():
    with pytest.raises(EstimatorParameterError, match="backend = 'gpu': allowed compiled"):
        StateConfig(backend='gpu')
