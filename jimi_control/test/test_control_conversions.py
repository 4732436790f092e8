import numpy as np
import pytest

from jimi_control.controller import ControlStatus
from jimi_control.conversions import (
    estimate_to_thesis,
    fill_status,
    fill_torque_command,
    robot_state_to_estimate,
    seconds_to_stamp,
    stamp_to_seconds,
    torque_command_to_dict,
)
from jimi_control.errors import StateError
from jimi_description.params import load_robot
from jimi_msgs.msg import (  # type: ignore[attr-defined]
    ControllerStatus,
    JointTorqueCommand,
    RobotState,
)


def test_robot_state_round_trip_through_the_message():
    robot = load_robot('design')
    rng = np.random.default_rng(9)
    for _ in range(10):
        q = np.array([0.1, 0.9, *rng.uniform(-0.6, 0.6, 3)])
        v = rng.uniform(-2, 2, 5)
        msg = RobotState()
        for k, x in estimate_to_thesis(q, v, robot).items():
            setattr(msg, k, x)
        msg.contact, msg.grf_x, msg.grf_z = 2, 3.0, 250.0
        msg.header.stamp.sec, msg.header.stamp.nanosec = 12, 500_000_000
        est = robot_state_to_estimate(msg, robot)
        np.testing.assert_allclose(est.q, q, atol=1e-12)
        np.testing.assert_allclose(est.v, v, atol=1e-10)
        assert est.stamp == 12.5 and est.contact == 2
        np.testing.assert_allclose(est.grf, [3.0, 250.0])


def test_non_finite_robot_state_is_refused():
    msg = RobotState()
    msg.theta_body = float('nan')
    with pytest.raises(StateError, match='non-finite'):
        robot_state_to_estimate(msg, load_robot('design'))


def test_stamps_round_trip():
    msg = JointTorqueCommand()
    for t in (0.0, 1.25, 1234.999999999, 7.0000000004):
        seconds_to_stamp(t, msg.header.stamp)
        assert stamp_to_seconds(msg.header.stamp) == pytest.approx(t, abs=1e-9)
        assert 0 <= msg.header.stamp.nanosec < 1_000_000_000


def test_torque_command_round_trip_and_refusals():
    msg = fill_torque_command(JointTorqueCommand(), 2.0, np.array([-12.5, 80.0]))
    assert torque_command_to_dict(msg) == {'hip': -12.5, 'knee': 80.0}
    msg.torque = [1.0]
    with pytest.raises(StateError, match='names'):
        torque_command_to_dict(msg)
    msg.torque = [1.0, float('inf')]
    with pytest.raises(StateError, match='knee'):
        torque_command_to_dict(msg)


def test_status_fills_every_field():
    st = ControlStatus(
        stamp=3.5,
        phase=1,
        hop_count=7,
        qp_status=4,
        safety_state=3,
        safety_reason='stale',
        desired_grf_z=321.0,
        last_liftoff=3.25,
    )
    msg = fill_status(ControllerStatus(), st)
    assert (msg.phase, msg.hop_count, msg.qp_status, msg.safety_state) == (1, 7, 4, 3)
    assert msg.safety_reason == 'stale' and msg.desired_grf_z == 321.0
    assert stamp_to_seconds(msg.last_liftoff) == 3.25
