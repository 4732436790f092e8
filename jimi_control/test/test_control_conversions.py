from diagnostic_msgs.msg import DiagnosticStatus
import numpy as np
import pytest

from jimi_common.contact import Contact
from jimi_control.controller import ControlStatus, Safety
from jimi_control.conversions import (
    actuator_measurement,
    controller_diagnostics,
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
    ActuatorState,
    ControllerStatus,
    HypoSeaEstimate,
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
        assert est.stamp == 12.5 and est.contact == Contact.STANCE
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
        state_stamp=3.48,
    )
    msg = fill_status(ControllerStatus(), st)
    assert (msg.phase, msg.hop_count, msg.qp_status, msg.safety_state) == (1, 7, 4, 3)
    assert msg.safety_reason == 'stale' and msg.desired_grf_z == 321.0
    assert stamp_to_seconds(msg.last_liftoff) == 3.25
    assert stamp_to_seconds(msg.state_stamp) == pytest.approx(3.48, abs=1e-9)


def test_an_estimate_is_used_for_its_own_sample_only():
    knee = load_robot('as_built').actuators['knee']
    state = ActuatorState(rotor_velocity=50.0, spring_deflection=0.1, joint_angle=-1.0)
    seconds_to_stamp(10.000, state.header.stamp)
    estimate = HypoSeaEstimate()
    estimate.effort = [1.0, 34.0, 1.5, 4.0]  # [i_m, thetadot_r, thetadot_j, tau_ee]
    seconds_to_stamp(10.000, estimate.header.stamp)
    same = actuator_measurement(state, estimate, knee.G_je, knee.G_er)
    assert same.rotor_velocity == 34.0
    assert same.deflection_rate == pytest.approx(34.0 / knee.G_er - knee.G_je * 1.5)
    # one sample older (the estimator has not fused this one yet): the board's own values
    seconds_to_stamp(9.999, estimate.header.stamp)
    older = actuator_measurement(state, estimate, knee.G_je, knee.G_er)
    assert older.rotor_velocity == 50.0 and np.isnan(older.deflection_rate)
    assert older.stamp == pytest.approx(10.0)


@pytest.mark.parametrize(
    ('safety', 'level'),
    [
        (Safety.ARMED, DiagnosticStatus.OK),
        (Safety.DISARMED, DiagnosticStatus.WARN),
        (Safety.ESTOP, DiagnosticStatus.WARN),
        (Safety.STALE_STATE, DiagnosticStatus.WARN),
        (Safety.FALLEN, DiagnosticStatus.ERROR),
        (Safety.FAULT, DiagnosticStatus.ERROR),
    ],
)
def test_controller_diagnostics_level_follows_the_safety_state(safety, level):
    """OK only while armed; a fall or a fault is an ERROR; the counters are all there."""
    st = ControlStatus(
        safety_state=int(safety), safety_reason='' if safety == Safety.ARMED else 'why'
    )
    st.bad_states = 2
    got, message, values = controller_diagnostics(
        st, steps=7, rejected_states=3, rejected_commands=1
    )
    assert got == level
    assert message == ('armed' if safety == Safety.ARMED else 'why')
    assert values['steps'] == 7 and values['rejected_states'] == 5
    assert values['rejected_commands'] == 1 and values['safety_state'] == int(safety)
