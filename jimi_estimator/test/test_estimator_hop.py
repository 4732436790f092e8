"""The robot state estimate on simulated hops against jimi_sim's ground truth.

In-process closed loop (no DDS): jimi_sim's Simulator with its SensorSuite (Vicon 500 Hz,
5-10 ms latency, 0.2 mm / 2 mrad noise; 1 kHz joint samples with their torques), the robot
state estimator core, and the centroidal controller fed by the estimate (as over DDS).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from jimi_description.params import load_robot
from jimi_estimator.robot_state import (
    CONTACT_FLIGHT,
    CONTACT_STANCE,
    RobotStateEstimator,
    StateConfig,
    pose_from_quaternion,
)

pytest.importorskip('jimi_control')
pytest.importorskip('jimi_sim')

from jimi_control.controller import CentroidalController, EstimatedState, Safety
from jimi_control.gains import offline_gains
from jimi_sim.physics import SensorConfig
from jimi_sim.physics.sensors import SensorSuite
from jimi_sim.sim_plant import JimiSimPlant

ROBOT = load_robot('design')


def _feed(est: RobotStateEstimator, sensors: SensorSuite, sim, hide_poses: bool = False) -> int:
    """Give the estimator this step's Vicon poses (unless `hide_poses`) and joint samples.

    Returns how many poses were withheld.
    """
    hidden = 0
    for reading in sensors.vicon():
        if reading.occluded:
            continue
        if hide_poses:
            hidden += 1
            continue
        quat = pin.Quaternion(reading.rotation).coeffs()
        est.add_pose(
            pose_from_quaternion(reading.body, reading.capture_time, reading.position, quat)
        )
    hip, knee = sim.actuator_truth('hip'), sim.actuator_truth('knee')
    est.add_joints(
        sim.t,
        hip.joint_angle,
        knee.joint_angle,
        np.array([hip.joint_velocity, knee.joint_velocity]),
        np.array([hip.joint_torque, knee.joint_torque]),
    )
    return hidden


def run_loop(
    duration: float, config: StateConfig | None = None, seed: int = 1, settle: float = 0.1
) -> dict:
    """Controller on the estimate for `duration` [s] sim; errors vs truth and hop count.

    Errors count from `settle` [s] on (the filter starts from the base at rest).
    """
    plant = JimiSimPlant(ROBOT)
    sensors = SensorSuite(plant.sim, SensorConfig(enabled=True), seed=seed)
    sensors.reset()
    est = RobotStateEstimator(ROBOT, config)
    ctrl = CentroidalController(ROBOT, offline_gains())
    ctrl.arm(True)
    rows = []
    hops = 0
    fallen = ''
    for _ in range(round(duration / 1e-3)):
        sim = plant.sim
        _feed(est, sensors, sim)
        out = est.estimate(sim.t)
        truth = plant.state()
        if out is None:
            state = truth
        else:
            state = EstimatedState(stamp=sim.t, q=out.q, v=out.v, contact=out.contact, grf=out.grf)
            if sim.t >= settle:
                rows.append((out, truth))
        tau, status = ctrl.step(sim.t, state)
        hops = status.hop_count
        if status.safety_state != Safety.ARMED:
            fallen = status.safety_reason
            break
        plant.apply(tau, 1e-3)
    q_err = np.array([o.q - tr.q for o, tr in rows])
    v_err = np.array([o.v - tr.v for o, tr in rows])
    contact = np.array([o.contact == tr.contact for o, tr in rows])
    both = [(o, tr) for o, tr in rows if o.contact == tr.contact == CONTACT_STANCE]
    grf_err = np.array([o.grf - tr.grf for o, tr in both])
    return {
        'hops': hops,
        'fallen': fallen,
        'q_rms': np.sqrt(np.mean(q_err**2, axis=0)),
        'v_rms': np.sqrt(np.mean(v_err**2, axis=0)),
        'v_max': np.max(np.abs(v_err), axis=0),
        'contact_agreement': float(np.mean(contact)),
        'grf_rms': np.sqrt(np.mean(grf_err**2, axis=0)) if both else np.full(2, np.nan),
        'stance_seen': bool(any(o.contact == CONTACT_STANCE for o, _ in rows)),
        'flight_seen': bool(any(o.contact == CONTACT_FLIGHT for o, _ in rows)),
    }


@pytest.mark.timeout(600)
def test_controller_hops_on_the_estimate_with_small_velocity_error():
    res = run_loop(6.0)
    print(res)
    assert not res['fallen'], res['fallen']
    assert res['hops'] >= 8
    assert np.all(res['q_rms'][:3] < [2e-3, 2e-3, 5e-3])  # [m, m, rad]
    # base rates [m/s, m/s, rad/s]; measured 0.007, 0.058, 0.050 (the vertical one mostly the
    # impact sample itself). The Vicon-differencing CV filter had 0.12, 0.12, 0.68 over DDS.
    assert np.all(res['v_rms'][:3] < [0.03, 0.1, 0.1])
    assert res['contact_agreement'] > 0.99  # measured 0.997: one sample late per transition
    assert math.isfinite(float(res['v_max'].max()))
    # the rigid-contact force of the measured torques is the simulator's [N]
    assert np.all(res['grf_rms'] < 20.0)


def test_momentum_model_learns_a_holding_force():
    """Held still in the air (a hand, a stand): the estimate settles instead of falling."""
    from jimi_description.model import build_model

    jm = build_model(ROBOT)
    data = jm.model.createData()
    q = np.array([0.2, 0.9, 0.05, -0.4, 0.8])
    pin.framesForwardKinematics(jm.model, data, q)
    M = data.oMf[jm.model.getFrameId('thigh_com')]
    quat = pin.Quaternion(M.rotation).coeffs()
    est = RobotStateEstimator(ROBOT)
    out = None
    for k in range(1500):
        t = k * 1e-3
        est.add_joints(t, q[3], q[4], np.zeros(2), np.zeros(2))
        if k % 2 == 0:
            est.add_pose(pose_from_quaternion('thigh', t, np.array(M.translation), quat))
        out = est.estimate(t)
    assert out is not None
    assert out.contact == CONTACT_FLIGHT
    np.testing.assert_allclose(out.q, q, atol=1e-4)  # [m, rad]
    np.testing.assert_allclose(out.p_c, 0.0, atol=0.02)  # [kg m/s]


@pytest.mark.timeout(600)
def test_the_hyposeas_hop_through_300_ms_occlusions_of_every_vicon_body_in_stance():
    """As built on the HypoSEAs (their gait), controller on the estimate: every 2 s, at the
    next stance, no Vicon pose of any body reaches the estimator for 300 ms."""
    from jimi_control.phase import Phase

    robot = load_robot('as_built')
    plant = JimiSimPlant(robot, actuators='hyposea', initial='standing', substeps=2)
    sensors = SensorSuite(plant.sim, SensorConfig(enabled=True), seed=3)
    sensors.reset()
    est = RobotStateEstimator(robot)
    ctrl = CentroidalController(robot, offline_gains(hyposea=True))
    ctrl.arm(True)
    hidden_until, next_window = -1.0, 3.0  # [s]
    windows, hidden, hops = 0, 0, 0
    for _ in range(round(30.0 / 1e-3)):
        sim = plant.sim
        if sim.t >= next_window and ctrl.status.phase == Phase.STANCE:
            hidden_until, next_window = sim.t + 0.3, sim.t + 2.0
            windows += 1
        hidden += _feed(est, sensors, sim, hide_poses=sim.t < hidden_until)
        out = est.estimate(sim.t)
        state = (
            plant.state()
            if out is None
            else EstimatedState(stamp=sim.t, q=out.q, v=out.v, contact=out.contact, grf=out.grf)
        )
        tau, status = ctrl.step(sim.t, state)
        hops = status.hop_count
        assert status.safety_state == Safety.ARMED, (sim.t, hops, status.safety_reason)
        plant.apply(tau, 1e-3)
    assert hops >= 50
    assert windows >= 13
    # 3 bodies at 500 Hz for 0.3 s per window: the poses really were withheld
    assert hidden >= 0.9 * windows * 3 * 500 * 0.3
