"""Robot state from one Vicon body + joint angles: exact reconstruction, switching, momenta."""

import functools
import math

import numpy as np
import pinocchio as pin
import pytest

from jimi_description.model import IDX_HIP, IDX_KNEE, build_model
from jimi_description.params import load_robot
from jimi_estimator.errors import EstimatorParameterError, MeasurementError
from jimi_estimator.robot_state import (
    BODIES,
    STATUS_BODY_SWITCHED,
    STATUS_POSE_STALE,
    Pose,
    RobotStateEstimator,
    StateConfig,
    pose_from_quaternion,
)

ROBOT = load_robot('as_built')
JM = build_model(ROBOT)
FRAMES = {'body': 'body_com', 'thigh': 'thigh_com', 'shank': 'shank_com'}


def truth_pose(q, body, t, noise=None, rng=None, bias=0.0):
    data = JM.model.createData()
    pin.framesForwardKinematics(JM.model, data, q)
    M = data.oMf[JM.model.getFrameId(FRAMES[body])]
    quat = pin.Quaternion(M.rotation).coeffs()  # x, y, z, w
    pos = np.array(M.translation) + np.array([bias, 0.0, 0.0])
    if noise:
        pos = pos + rng.normal(0, noise, 3)
    return pose_from_quaternion(body, t, pos, quat)


def trajectory(t):
    q = np.array(
        [
            0.1 + 0.5 * t,
            0.8 + 0.05 * np.sin(6 * t),
            0.1 * np.sin(3 * t),
            -0.4 + 0.2 * np.sin(5 * t),
            0.8 + 0.3 * np.sin(4 * t),
        ]
    )
    v = np.array(
        [0.5, 0.3 * np.cos(6 * t), 0.3 * np.cos(3 * t), 1.0 * np.cos(5 * t), 1.2 * np.cos(4 * t)]
    )
    return q, v


@pytest.mark.parametrize('body', BODIES)
def test_any_single_body_gives_the_full_configuration(body):
    rng = np.random.default_rng(0)
    est = RobotStateEstimator(ROBOT)
    for _ in range(5):
        q = pin.randomConfiguration(JM.model, -np.ones(5), np.ones(5))
        est2 = RobotStateEstimator(ROBOT)
        est2.add_joints(0.0, q[3], q[4])
        est2.add_pose(truth_pose(q, body, 0.0))
        out = est2.estimate(0.0)
        np.testing.assert_allclose(out.q, q, atol=1e-9)
        assert out.source_body == body
    del est, rng


def test_centroidal_momentum_matches_sum_of_link_momenta():
    q, v = trajectory(0.3)
    est = RobotStateEstimator(ROBOT)
    out = est._derived(0.0, q, v, 0, 0.0)
    data = JM.model.createData()
    pin.forwardKinematics(JM.model, data, q, v)
    pin.updateFramePlacements(JM.model, data)
    p = np.zeros(3)
    for name, link in (
        ('body_com', ROBOT.body),
        ('thigh_com', ROBOT.thigh),
        ('shank_com', ROBOT.shank),
    ):
        fid = JM.model.getFrameId(name)
        vel = pin.getFrameVelocity(JM.model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        p += link.mass * vel.linear
    np.testing.assert_allclose(out.p_c, [p[0], p[2]], rtol=1e-9, atol=1e-9)
    assert out.total_mass == pytest.approx(ROBOT.total_mass)
    np.testing.assert_allclose(out.com_rate * out.total_mass, out.p_c, rtol=1e-12)


@pytest.mark.parametrize('base_model', ['kinematic', 'momentum'])
def test_tracking_with_latency_occlusion_switch_and_no_jump(base_model):
    # The trajectory is kinematic only (the base moves at will, no ground): the momentum model
    # follows it through its external force state; physical hops in test_estimator_hop
    rng = np.random.default_rng(3)
    cfg = StateConfig(base_model=base_model)
    est = RobotStateEstimator(ROBOT, cfg)
    latency = 0.008
    outputs = []
    for k in range(1500):  # 1.5 s at 1 kHz joints, 500 Hz Vicon
        t = k * 1e-3
        q, v = trajectory(t)
        est.add_joints(t, q[3], q[4], rates=v[3:])
        if k % 2 == 0 and t >= latency:
            tc = t - latency
            qc, _ = trajectory(tc)
            for body in BODIES:
                occluded = body == 'body' and 0.6 <= tc < 1.0
                if not occluded:
                    # the thigh's markers carry a 5 mm calibration error: a naive switch jumps
                    bias = 5e-3 if body == 'thigh' else 0.0
                    est.add_pose(truth_pose(qc, body, tc, noise=3e-4, rng=rng, bias=bias))
        out = est.estimate(t)
        if out is not None:
            outputs.append((t, out, q, v))
    late = [(t, o, q, v) for t, o, q, v in outputs if t > 0.2]
    before = [(t, o, q, v) for t, o, q, v in late if o.source_body == 'body']
    err = np.array([o.q[:3] - q[:3] for _, o, q, _ in before])
    assert np.sqrt(np.mean(err[:, :2] ** 2)) < 2e-3  # latency compensated (8 ms * 0.5 m/s = 4 mm)
    verr = np.array([o.v[:2] - v[:2] for _, o, _, v in late])
    # differencing 0.3 mm noise at 500 Hz alone gives sqrt(2) 0.3 mm / 2 ms = 0.21 m/s
    assert np.sqrt(np.mean(verr**2)) < 0.15
    sources = [o.source_body for _, o, _, _ in late]
    # switched to the thigh on occlusion; stays there while it is fresh (no needless switch)
    assert 'thigh' in sources and sources[0] == 'body'
    assert est.switches == 1
    assert any(o.status_flags & STATUS_BODY_SWITCHED for _, o, _, _ in late)
    # no jump: the output step at the switch is no larger than the ordinary (noise) steps
    qs = np.array([o.q[:3] for _, o, _, _ in late])
    steps = np.abs(np.diff(qs, axis=0)).max(axis=1)
    at_switch = [
        i - 1 for i, (_, o, _, _) in enumerate(late) if o.status_flags & STATUS_BODY_SWITCHED
    ]
    assert at_switch
    ordinary = np.delete(steps, at_switch)
    assert steps[at_switch].max() <= 1.5 * np.percentile(ordinary, 99)
    assert steps[at_switch].max() < 2.5e-3  # half the 5 mm calibration error
    # ...which is then absorbed smoothly: the output converges to the thigh's (biased) frame
    _, o_end, q_end, _ = late[-1]
    assert o_end.q[0] - q_end[0] == pytest.approx(5e-3, abs=1.5e-3)


def test_stale_pose_is_flagged_and_bad_poses_rejected():
    est = RobotStateEstimator(ROBOT)
    q, _ = trajectory(0.0)
    est.add_joints(0.0, q[3], q[4])
    est.add_pose(truth_pose(q, 'body', 0.0))
    assert est.estimate(0.001).status_flags & STATUS_POSE_STALE == 0
    assert est.estimate(0.2).status_flags & STATUS_POSE_STALE
    with pytest.raises(MeasurementError, match='not after'):
        est.add_pose(Pose('body', 0.0, 0.0, 0.0, 0.0))
    with pytest.raises(MeasurementError, match='occluded'):
        pose_from_quaternion('body', 1.0, np.zeros(3), np.zeros(4))
    with pytest.raises(MeasurementError, match='unknown Vicon body'):
        pose_from_quaternion('head', 1.0, np.zeros(3), np.array([0, 0, 0, 1.0]))
    assert est.rejected == 1
    with pytest.raises(EstimatorParameterError, match='pose_timeout'):
        StateConfig(pose_timeout=-1.0)


def test_body_angle_stays_continuous_through_pi():
    est = RobotStateEstimator(ROBOT)
    out = None
    for k in range(400):  # body rotating at 10 rad/s through +pi
        t = k * 2e-3
        q = np.array([0.0, 0.8, 2.5 + 10.0 * t, -0.4, 0.8])
        est.add_joints(t, q[3], q[4])
        est.add_pose(truth_pose(q, 'body', t))
        out = est.estimate(t)
        assert out.q[2] == pytest.approx(q[2], abs=0.05)
    assert out.q[2] > 2 * np.pi  # more than a full turn, unwrapped


RAMP_START = (0.3, 1.0)  # [rad] hip, knee
RAMP_RATE = (2.0, -3.0)  # [rad/s]


@functools.cache
def _encoder_ramp_rates(joint_accel_std: float) -> np.ndarray:
    """Joint rates published (estimate().v) for a quantized joint ramp fed at 1 kHz, no rates.

    hip = 0.3 + 2 t, knee = 1.0 - 3 t [rad], each floored to the 8192-count encoder step, for
    0.5 s (the kinematic base model, started by one pose: the joint rates do not depend on it).
    Rows of the last 0.3 s, columns hip, knee [rad/s].
    """
    step = 2.0 * math.pi / 8192
    est = RobotStateEstimator(
        ROBOT, StateConfig(base_model='kinematic', joint_accel_std=joint_accel_std)
    )
    rates = []
    for k in range(500):
        t = k * 1e-3
        ramp = zip(RAMP_START, RAMP_RATE, strict=True)
        hip, knee = (math.floor((a + w * t) / step) * step for a, w in ramp)
        est.add_joints(t, hip, knee, rates=None)
        if k == 0:
            est.add_pose(truth_pose(np.array([0.1, 0.8, 0.0, hip, knee]), 'body', t))
        out = est.estimate(t)
        if k >= 200:
            rates.append(out.v[[IDX_HIP, IDX_KNEE]])
    return np.array(rates)


def _rms_error(joint_accel_std: float) -> np.ndarray:
    return np.sqrt(np.mean((_encoder_ramp_rates(joint_accel_std) - RAMP_RATE) ** 2, axis=0))


def test_joint_rate_filter_follows_an_encoder_ramp_without_bias():
    filtered = _encoder_ramp_rates(10.0)
    np.testing.assert_allclose(filtered.mean(axis=0), RAMP_RATE, atol=0.05)
    differenced = _rms_error(0.0)  # joint_accel_std 0: backward-difference rates
    assert np.all(differenced > 0.1)  # the quantization noise is really there
    # the shipped tuning at least halves it on both joints (measured: hip 0.169 against
    # 0.698 rad/s, knee 0.148 against 0.356: a 3-count step every ~11 ms leaves a spike)
    assert np.all(_rms_error(10.0) <= differenced / 2.0), (_rms_error(10.0), differenced)


def test_negative_joint_accel_std_is_refused_by_name():
    with pytest.raises(EstimatorParameterError, match='joint_accel_std'):
        StateConfig(joint_accel_std=-1.0)


def test_flight_momentum_falls_at_the_gravity_of_the_robots_plane():
    """In flight h_z changes only by gravity: on the as-built backboard g cos(theta_B)."""
    for name in ('design', 'as_built'):
        robot = load_robot(name)
        est = RobotStateEstimator(robot, StateConfig())
        assert est.gravity == pytest.approx(robot.plane_gravity, rel=1e-12)
    assert load_robot('as_built').plane_gravity < 9.5 < load_robot('design').plane_gravity
