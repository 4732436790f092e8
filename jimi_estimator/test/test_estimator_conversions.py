"""conversions.py: message <-> core round trips and error contracts."""

import math

from geometry_msgs.msg import PoseStamped
from hypothesis import given
from hypothesis import strategies as st
import numpy as np
import pinocchio as pin
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState

from jimi_description.params import PHI_NAMES, load_robot
from jimi_estimator.conversions import (
    fill_estimate,
    fill_robot_state,
    joints_from_joint_state,
    measurement_from_state,
    pose_from_msg,
    seconds_to_stamp,
    stamp_to_seconds,
)
from jimi_estimator.errors import MeasurementError
from jimi_estimator.filters import FilterConfig, HypoSeaFilter, Measurement
from jimi_estimator.robot_state import RobotStateEstimator
from jimi_msgs.msg import ActuatorState, HypoSeaEstimate, RobotState  # type: ignore[attr-defined]

P = load_robot('as_built').actuators['knee']


@given(st.floats(0.0, 1e6))
def test_stamp_round_trip(t):
    msg = ActuatorState()
    seconds_to_stamp(t, msg.header.stamp)
    assert 0 <= msg.header.stamp.nanosec < 1_000_000_000
    assert stamp_to_seconds(msg.header.stamp) == pytest.approx(t, abs=1e-9)


def test_actuator_state_to_measurement_and_estimate_to_message_round_trip():
    msg = ActuatorState()
    seconds_to_stamp(12.5, msg.header.stamp)
    msg.motor_current, msg.rotor_angle, msg.spring_deflection = 1.5, 3.0, 0.2
    msg.applied_voltage, msg.rotor_velocity = 12.0, math.nan
    m = measurement_from_state(deserialize_message(serialize_message(msg), ActuatorState))
    assert (m.t, m.current, m.rotor_angle, m.deflection, m.voltage) == (12.5, 1.5, 3.0, 0.2, 12.0)
    assert math.isnan(m.rotor_velocity)
    f = HypoSeaFilter(P, FilterConfig())
    f.step(m)
    est = f.step(Measurement(12.501, 1.6, 3.01, 0.2, 12.0))
    out = fill_estimate(HypoSeaEstimate(), 'knee', 0, est, P, {'R_m': 0.1}, f.counters)
    back = deserialize_message(serialize_message(out), HypoSeaEstimate)
    np.testing.assert_array_equal(back.state, est.x)
    np.testing.assert_array_equal(np.reshape(back.state_covariance, (4, 4)), est.P)
    assert list(back.parameter_names) == list(PHI_NAMES)
    assert back.parameters[0] == P.R_m and back.parameter_std[0] == 0.1
    assert back.power_electrical == pytest.approx(est.power.electrical)
    assert back.samples_fused == 2 and back.joint_torque == pytest.approx(est.joint_torque)


def test_joint_state_and_pose_conversions():
    js = JointState(name=['knee', 'hip'], position=[0.8, -0.4], velocity=[1.0, 2.0])
    seconds_to_stamp(3.0, js.header.stamp)
    t, hip, knee, rates = joints_from_joint_state(js)
    assert (t, hip, knee) == (3.0, -0.4, 0.8) and list(rates) == [2.0, 1.0]
    with pytest.raises(MeasurementError, match='need hip and knee'):
        joints_from_joint_state(JointState(name=['ankle'], position=[0.0]))
    pose = PoseStamped()
    seconds_to_stamp(3.0, pose.header.stamp)
    pose.pose.position.x, pose.pose.position.z = 0.1, 0.9
    qx, qy, qz, qw = pin.Quaternion(pin.rpy.rpyToMatrix(0.0, -0.3, 0.0)).coeffs()
    pose.pose.orientation.x, pose.pose.orientation.y = qx, qy
    pose.pose.orientation.z, pose.pose.orientation.w = qz, qw
    p = pose_from_msg('body', pose)
    assert p.theta == pytest.approx(0.3)  # pitch -0.3 about +y = thesis +0.3 (about -y)
    assert (p.x, p.z, p.t) == (0.1, 0.9, 3.0)


def test_robot_state_message_carries_the_estimate():
    est = RobotStateEstimator(load_robot('as_built'))
    q = np.array([0.1, 0.9, 0.05, -0.4, 0.8])
    out = est._derived(2.0, q, np.zeros(5), 0, 0.001)
    msg = deserialize_message(serialize_message(fill_robot_state(RobotState(), out)), RobotState)
    assert msg.header.frame_id == 'world' and stamp_to_seconds(msg.header.stamp) == 2.0
    assert (msg.hip_angle, msg.knee_angle, msg.theta_body) == pytest.approx((-0.4, 0.8, 0.05))
    assert msg.theta_thigh == pytest.approx(0.05 - 0.4) and msg.theta_shank == pytest.approx(0.45)
    assert msg.total_mass == pytest.approx(out.total_mass) and math.isnan(msg.grf_z)


def test_estimate_from_the_compiled_filters_array_is_the_same_message():
    from array import array

    from jimi_estimator.conversions import fill_estimate_values
    from jimi_estimator.hyposea_ekf import CompiledHypoSeaEkf

    p = load_robot('design').actuators['hip']
    f = CompiledHypoSeaEkf(p, FilterConfig())
    for k in range(5):  # the power flows exist from the second sample on
        m = Measurement(k * 1e-3, 0.5 + 0.1 * k, 0.01 * k, 0.002 * k, 3.0)
        est = f.step(m)
    params = array('d', [getattr(f.params, n) for n in PHI_NAMES])
    std = array('d', [0.1 if n == 'R_m' else 0.0 for n in PHI_NAMES])
    a = fill_estimate(HypoSeaEstimate(), 'hip', 0, est, f.params, {'R_m': 0.1}, f.counters)
    b = fill_estimate_values(HypoSeaEstimate(), 'hip', m.t, f._out, params, std, f.counters)
    assert a == b
