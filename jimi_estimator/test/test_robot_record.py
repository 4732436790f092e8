"""The robot identification's record: the base from the three Vicon bodies, and the Vicon
stamps' lag against the encoders."""

import numpy as np
import pytest

from jimi_description.params import load_robot
from jimi_estimator.errors import BagError, IdentificationError
from jimi_estimator.robot_record import (
    ActuatorSamples,
    BodyPoses,
    base_from_poses,
    has_vicon_poses,
    read_vicon_poses,
    vicon_lag,
)


@pytest.fixture(scope='module')
def robot():
    return load_robot('as_built')


def _motion(t):
    """A base and joint trajectory [m, rad]."""
    x = 0.3 * np.sin(1.1 * t)
    z = 0.9 + 0.05 * np.sin(2.3 * t)
    th_b = 0.2 * np.sin(0.7 * t + 0.3)
    hip = 0.6 * np.sin(1.9 * t)
    knee = 1.0 + 0.5 * np.sin(3.1 * t + 1.0)
    return x, z, th_b, hip, knee


def _encoders(t, hip, knee, robot):
    """Actuator samples whose joint angles (4.31) are hip, knee (no spring deflection)."""
    out = {}
    for name, q in (('hip', hip), ('knee', knee)):
        p = robot.actuators[name]
        zero = np.zeros_like(t)
        out[name] = ActuatorSamples(t, q * p.G_je * p.G_er, zero, zero, zero)
    return out


def _poses(t, x, z, th_b, hip, knee, robot):
    """Each link's CoM-frame pose (the Vicon subjects) of that motion."""
    th_t, th_s = th_b + hip, th_b + hip + knee

    def up(theta):
        return -np.sin(theta), np.cos(theta)

    ub, ut, us = up(th_b), up(th_t), up(th_s)
    body = (x + robot.body.a * ub[0], z + robot.body.a * ub[1])
    thigh = (x - robot.thigh.b * ut[0], z - robot.thigh.b * ut[1])
    knee_x, knee_z = x - robot.thigh.length * ut[0], z - robot.thigh.length * ut[1]
    shank = (knee_x - robot.shank.b * us[0], knee_z - robot.shank.b * us[1])
    return {
        'body': BodyPoses(t, *body, th_b),
        'thigh': BodyPoses(t, *thigh, th_t),
        'shank': BodyPoses(t, *shank, th_s),
    }


def test_the_three_bodies_give_back_the_base_they_were_made_of(robot):
    t = np.arange(0.0, 5.0, 0.002)
    x, z, th_b, hip, knee = _motion(t)
    poses = _poses(t, x, z, th_b, hip, knee, robot)
    base = base_from_poses(poses, _encoders(t, hip, knee, robot), robot)
    assert np.allclose(base.x_hip, x, atol=1e-9) and np.allclose(base.z_hip, z, atol=1e-9)
    assert np.allclose(base.theta_body, th_b, atol=1e-9)
    # the torso alone gives the same base, only noisier on the robot
    alone = base_from_poses({'body': poses['body']}, _encoders(t, hip, knee, robot), robot)
    assert np.allclose(alone.x_hip, x, atol=1e-9)
    with pytest.raises(IdentificationError, match=r'no Vicon pose of the torso'):
        base_from_poses({'thigh': poses['thigh']}, _encoders(t, hip, knee, robot), robot)


@pytest.mark.parametrize('late', [0.0, 0.004, -0.0065])
def test_the_vicon_stamps_lag_is_found_from_the_joint_angles(robot, late):
    t_enc = np.arange(0.0, 8.0, 0.001)
    t_vicon = np.arange(0.0, 8.0, 0.002)
    x, z, th_b, hip, knee = _motion(t_vicon)
    poses = _poses(t_vicon + late, x, z, th_b, hip, knee, robot)  # stamped `late` [s] late
    _, _, _, hip_e, knee_e = _motion(t_enc)
    assert vicon_lag(poses, _encoders(t_enc, hip_e, knee_e, robot), robot) == pytest.approx(
        late, abs=3e-4
    )
    # a Vicon subject set without thigh and shank cannot tell: no lag, not a guess
    assert (
        vicon_lag({'body': poses['body']}, _encoders(t_enc, hip_e, knee_e, robot), robot) is None
    )


@pytest.mark.parametrize('read', [has_vicon_poses, read_vicon_poses])
def test_a_missing_or_corrupt_bag_is_refused_naming_it(tmp_path, read):
    with pytest.raises(BagError, match='bag not found'):
        read(tmp_path / 'nowhere')
    garbage = tmp_path / 'cut.mcap'
    garbage.write_bytes(b'\x89MCAP0\r\n' + bytes(range(256)) * 4)  # a recorder killed early
    with pytest.raises(BagError, match=r'cut\.mcap: cannot read'):
        read(garbage)
