"""Phase machine chatter robustness and the controller's safety paths."""

import math

import numpy as np
import pytest

from jimi_control.controller import CentroidalController, EstimatedState, QPStatus, Safety
from jimi_control.errors import ControlParameterError
from jimi_control.gains import ControlGains
from jimi_control.phase import ContactEvidence, Phase, PhaseMachine, foot_loaded
from jimi_description.model import thesis_to_model
from jimi_description.params import load_robot


def test_chattering_contact_does_not_toggle_the_phase():
    pm = PhaseMachine(touchdown_samples=2, liftoff_samples=3, min_phase_time=0.04)
    events = []
    for k in range(200):  # contact signal flips every sample for 0.2 s
        ev = pm.update(k * 1e-3, loaded=k % 2 == 0)
        if ev:
            events.append(ev)
    assert events == []
    assert pm.phase == Phase.FLIGHT


def test_debounce_and_dwell():
    pm = PhaseMachine(touchdown_samples=2, liftoff_samples=3, min_phase_time=0.04)
    assert pm.update(0.0, True) is None
    assert pm.update(0.001, True) == 'touchdown'
    # a lift-off inside the dwell is held back, then taken once dwell and debounce hold
    got = [pm.update(0.002 + k * 1e-3, False) for k in range(60)]
    assert got.count('liftoff') == 1
    assert got.index('liftoff') >= 0.04 / 1e-3 - 3


def test_contact_evidence_without_a_report_uses_force_then_height():
    assert foot_loaded(ContactEvidence(2, math.nan, 0.3, 0.0), 15.0, 0.005)
    assert not foot_loaded(ContactEvidence(1, 400.0, 0.0, 0.0), 15.0, 0.005)
    assert foot_loaded(ContactEvidence(0, 40.0, 0.1, 0.0), 15.0, 0.005)
    assert not foot_loaded(ContactEvidence(0, 5.0, 0.0, 0.0), 15.0, 0.005)
    assert foot_loaded(ContactEvidence(0, math.nan, 0.001, -0.2), 15.0, 0.005)
    assert not foot_loaded(ContactEvidence(0, math.nan, 0.001, 0.5), 15.0, 0.005)


@pytest.fixture
def ctrl():
    return CentroidalController(load_robot('design'))


def _state(t, theta_b=0.0, height=0.1, v=None):
    robot = load_robot('design')
    q = thesis_to_model(-0.45, 0.45, theta_b, 0.0, height, robot)
    vel = np.zeros(5) if v is None else v
    return EstimatedState(stamp=t, q=q, v=vel, contact=1, grf=np.zeros(2))


def test_disarmed_gives_the_safe_damping_torque(ctrl):
    v = np.array([0, 0, 0, 3.0, -100.0])
    tau, st = ctrl.step(0.0, _state(0.0, v=v))
    assert st.safety_state == Safety.DISARMED
    assert tau[0] == pytest.approx(-ctrl.gains.safe_damping * 3.0)
    assert tau[1] == pytest.approx(ctrl.gains.safe_torque_limit)  # clipped


def test_estop_latches_refuses_arming_and_leaves_disarmed(ctrl):
    ctrl.arm(True)
    ctrl.set_estop(True)
    assert ctrl.step(0.0, _state(0.0))[1].safety_state == Safety.ESTOP
    ok, msg = ctrl.arm(True)
    assert not ok and 'e-stop' in msg
    ctrl.set_estop(False)
    assert ctrl.step(0.001, _state(0.001))[1].safety_state == Safety.DISARMED
    assert ctrl.arm(True)[0]
    assert ctrl.step(0.002, _state(0.002))[1].safety_state == Safety.ARMED


def test_stale_state_goes_safe_and_recovers_when_fresh(ctrl):
    ctrl.arm(True)
    old = _state(0.0)
    _, st = ctrl.step(0.5, old)
    assert st.safety_state == Safety.STALE_STATE and 'old' in st.safety_reason
    assert st.state_stamp == 0.0  # the judged state's stamp is reported
    _, st = ctrl.step(0.5, _state(0.5))
    assert st.safety_state == Safety.ARMED and st.state_stamp == 0.5
    _, st = ctrl.step(0.6, None)
    assert st.safety_state == Safety.STALE_STATE


def test_fall_is_latched_until_disarm(ctrl):
    ctrl.arm(True)
    _, st = ctrl.step(0.0, _state(0.0, theta_b=1.2))
    assert st.safety_state == Safety.FALLEN and 'theta_b' in st.safety_reason
    _, st = ctrl.step(0.001, _state(0.001))  # upright again: still latched
    assert st.safety_state == Safety.FALLEN
    ctrl.arm(False)
    ctrl.arm(True)
    assert ctrl.step(0.002, _state(0.002))[1].safety_state == Safety.ARMED
    _, st = ctrl.step(0.003, _state(0.003, height=-0.5))
    assert st.safety_state == Safety.FALLEN and 'CoM height' in st.safety_reason


def test_non_finite_state_is_a_counted_fault(ctrl):
    ctrl.arm(True)
    bad = _state(0.0)
    bad.v[2] = math.nan
    tau, st = ctrl.step(0.0, bad)
    assert st.safety_state == Safety.FAULT and st.bad_states == 1
    assert np.all(tau == 0.0)


def test_requested_gains_are_swapped_in_by_the_next_step(ctrl):
    ctrl.request_gains(ctrl.gains.with_updates({'K_cP': 70.0}))
    assert ctrl.gains.K_cP == 50.0 and ctrl.latest_gains.K_cP == 70.0
    ctrl.step(0.0, _state(0.0))
    assert ctrl.gains.K_cP == 70.0


def test_retune_swaps_gains_and_refuses_bad_values(ctrl):
    ctrl.set_gains(ctrl.gains.with_updates({'K_R': 4200.0, 'h_R': 0.05}))
    assert ctrl.gains.K_R == 4200.0 and ctrl.rocket_rise == 0.05
    with pytest.raises(ControlParameterError):
        ctrl.set_gains(ctrl.gains.with_updates({'K_R': -3.0}))
    assert ctrl.gains.K_R == 4200.0
    with pytest.raises(ControlParameterError, match='apex_height'):
        ctrl.set_apex_target(2.0)
    with pytest.raises(ControlParameterError, match='not finite'):
        ctrl.set_speed_target(math.inf)
    ctrl.set_speed_target(9.0)
    assert ctrl.speed_target == ctrl.gains.speed_limit


def test_failed_qp_falls_back_to_the_thesis_solve_and_is_counted():
    robot = load_robot('design')
    ctrl = CentroidalController(robot, ControlGains.from_dict({'qp_time_limit': 1e-5}))
    ctrl.arm(True)
    q = thesis_to_model(-0.45, 0.45, 0.0, 0.0, 0.0, robot)
    st = EstimatedState(stamp=0.0, q=q, v=np.zeros(5), contact=2, grf=np.array([0.0, 100.0]))
    ctrl.step(0.0, st)  # first solve sets OSQP up (not held to the limit)
    for k in range(1, 6):
        st.stamp = k * 1e-3
        q2 = q.copy()
        q2[1] -= 0.002 * k  # the CoM sinks: the rocket asks for force
        st.q = q2
        tau, status = ctrl.step(k * 1e-3, st)
        assert np.all(np.isfinite(tau))
    assert status.qp_failures >= 4
    assert status.qp_status == QPStatus.LATE


@pytest.mark.parametrize('unload', [0.0, 1.0])
def test_lift_off_swings_at_once_or_unloads_until_the_foot_leaves(unload):
    robot = load_robot('design')
    gains = ControlGains.from_dict({'unload_until_liftoff': unload, 'qp_time_limit': 0.1})
    ctrl = CentroidalController(robot, gains)
    ctrl.arm(True)
    q = thesis_to_model(-0.3, 0.3, 0.0, 0.0, 0.0, robot)
    v = np.zeros(5)
    st = EstimatedState(stamp=0.0, q=q, v=v, contact=2, grf=np.array([0.0, 100.0]))
    ctrl.step(0.0, st)  # touch-down here: y_cTD = this CoM height
    # 0.1 s later the CoM is 5 cm higher and rising fast: F_zd < liftoff_force
    q_up = q.copy()
    q_up[1] += 0.05
    v_up = np.zeros(5)
    v_up[1] = 1.0
    phases = []
    for k in range(1, 4):
        t = 0.1 + k * 1e-3
        _, status = ctrl.step(t, EstimatedState(t, q_up, v_up, 2, np.array([0.0, 20.0])))
        phases.append(status.phase)
    if unload == 0.0:
        assert phases[-1] == Phase.FLIGHT
    else:
        assert phases == [Phase.STANCE] * 3
        assert status.desired_grf_z == pytest.approx(0.0, abs=0.5)
        for k in range(4, 9):  # the foot is reported off the ground: lift-off after debounce
            t = 0.1 + k * 1e-3
            _, status = ctrl.step(t, EstimatedState(t, q_up, v_up, 1, np.array([0.0, 0.0])))
        assert status.phase == Phase.FLIGHT


def test_stance_qp_acts_on_the_state_predicted_by_the_last_accelerations():
    """stance_lookahead: the QP's snapshot is the Taylor step q + L v + L^2/2 qdd, v + L qdd
    from the previous stance solution; off (0) or without one, the sampled state itself."""
    robot = load_robot('design')
    ctrl = CentroidalController(robot, ControlGains.from_dict({'qp_time_limit': 0.1}))
    ctrl.arm(True)
    q = thesis_to_model(-0.3, 0.3, 0.0, 0.0, 0.0, robot)
    v = np.array([0.5, 1.0, 0.2, -3.0, 4.0])
    st = EstimatedState(stamp=0.0, q=q, v=v, contact=2, grf=np.array([0.0, 100.0]))
    ctrl.step(0.0, st)
    qdd = ctrl._qdd_previous
    assert qdd is not None and np.all(np.isfinite(qdd))  # set by the stance solve
    snap = ctrl.dyn.snapshot(q, v)
    lead = ctrl.gains.stance_lookahead
    assert lead == 5e-4
    predicted = ctrl._predicted(st, snap)
    np.testing.assert_allclose(predicted.q, q + lead * v + 0.5 * lead**2 * qdd, atol=1e-15)
    np.testing.assert_allclose(predicted.v, v + lead * qdd, atol=1e-15)
    assert not np.allclose(predicted.v, v)  # it really moved
    ctrl.set_gains(ctrl.gains.with_updates({'stance_lookahead': 0.0}))
    assert ctrl._predicted(st, snap) is snap
    ctrl._qdd_previous = None
    ctrl.set_gains(ctrl.gains.with_updates({'stance_lookahead': 5e-4}))
    assert ctrl._predicted(st, snap) is snap  # first stance step: nothing to predict with
