"""Safety layer: every path to the safe output, its reason, its latch, and re-arming."""

import math

import pytest

from jimi_driver.errors import ConfigError
from jimi_hardware.protocol import Fault, Mode
from jimi_hardware.safety import CommandRequest, Feedback, SafetyLayer, SafetyLimits

LIMITS = SafetyLimits(
    max_current=20.0,
    max_duty=0.9,
    max_voltage=40.0,
    overvoltage=46.0,
    overvoltage_hysteresis=2.0,
    joint_min=-2.0,
    joint_max=2.0,
    wiring_limit=3.0,
    command_timeout=0.05,
    rotor_direction=1,
)
OK = Feedback(joint_angle=0.0, bus_voltage=42.0, motor_current=1.0)


def armed(limits: SafetyLimits = LIMITS) -> SafetyLayer:
    layer = SafetyLayer(limits)
    assert layer.arm(True, calibrated=True) == (True, 'armed')
    return layer


def duty(value: float, at: float = 0.0) -> CommandRequest:
    return CommandRequest(Mode.DUTY, value, received=at)


def test_a_fresh_in_limit_command_passes_unchanged():
    decision = armed().decide(0.01, duty(0.5), OK)
    assert (decision.mode, decision.setpoint, decision.faults, decision.reason) == (
        Mode.DUTY,
        0.5,
        0,
        '',
    )
    assert not decision.safe


def test_starts_disarmed_and_refuses_to_drive():
    decision = SafetyLayer(LIMITS).decide(0.0, duty(0.5), OK)
    assert decision.safe and decision.faults == Fault.DISARMED
    assert decision.reason.startswith('disarmed')


def test_command_timeout_is_exactly_the_configured_age():
    layer = armed()
    assert not layer.decide(0.05, duty(0.5, at=0.0), OK).safe  # age == timeout: still fresh
    late = layer.decide(0.0501, duty(0.5, at=0.0), OK)
    assert late.safe and late.faults == Fault.COMMAND_TIMEOUT
    assert 'timeout' in late.reason and '50.1 ms' in late.reason
    assert layer.decide(0.0, None, OK).faults == Fault.COMMAND_TIMEOUT


def test_estop_wins_over_everything_and_needs_rearming():
    layer = armed()
    layer.set_estop(True)
    decision = layer.decide(0.0, duty(0.5), OK)
    assert decision.safe and decision.faults & Fault.ESTOP
    assert layer.arm(True, calibrated=True) == (False, 'refused: e-stop is active')
    layer.set_estop(False)
    assert layer.decide(0.0, duty(0.5), OK).safe  # releasing the e-stop does not re-arm
    assert layer.arm(True, calibrated=True)[0]
    assert not layer.decide(0.0, duty(0.5), OK).safe


def test_overvoltage_latches_and_rearm_waits_for_hysteresis():
    layer = armed()
    high = Feedback(0.0, 46.5, 0.0)
    decision = layer.decide(0.0, duty(0.5), high)
    assert decision.safe and decision.faults & Fault.OVERVOLTAGE
    assert 'overvoltage' in decision.reason and '46.50 V' in decision.reason
    # voltage back below the trip but inside the hysteresis band: still refused
    layer.decide(0.0, duty(0.5), Feedback(0.0, 45.0, 0.0))
    ok, message = layer.arm(True, calibrated=True)
    assert not ok and '44.00 V' in message
    assert layer.decide(0.0, duty(0.5), Feedback(0.0, 43.0, 0.0)).safe  # still latched
    assert layer.arm(True, calibrated=True)[0]
    assert not layer.decide(0.0, duty(0.5), Feedback(0.0, 43.0, 0.0)).safe


def test_measured_overcurrent_latches():
    layer = armed()
    decision = layer.decide(0.0, duty(0.1), Feedback(0.0, 42.0, -25.5))  # > 1.25 x 20 A
    assert decision.safe and decision.faults & Fault.OVERCURRENT
    assert layer.decide(0.0, duty(0.1), OK).safe  # latched until re-armed


@pytest.mark.parametrize(
    ('mode', 'setpoint', 'word'),
    [(Mode.DUTY, 0.95, 'duty'), (Mode.VOLTAGE, -41.0, 'voltage'), (Mode.CURRENT, 20.5, 'current')],
)
def test_over_limit_setpoints_are_refused(mode, setpoint, word):
    decision = armed().decide(0.0, CommandRequest(mode, setpoint), OK)
    assert decision.safe and decision.faults == Fault.LIMIT and word in decision.reason


def test_command_limits_tighten_but_never_loosen():
    layer = armed()
    tight = CommandRequest(Mode.DUTY, 0.5, max_duty=0.4)
    assert layer.decide(0.0, tight, OK).safe
    loose = CommandRequest(Mode.DUTY, 0.85, max_duty=1.0)
    decision = layer.decide(0.0, loose, OK)
    assert not decision.safe and decision.max_duty == 0.9


def test_clamp_policy_clamps_and_flags():
    limits = SafetyLimits(**{**LIMITS.__dict__, 'clamp': True})
    decision = armed(limits).decide(0.0, duty(-0.97), OK)
    assert decision.mode == Mode.DUTY and decision.setpoint == -0.9
    assert decision.faults == Fault.LIMIT


def test_joint_range_blocks_outward_and_allows_inward():
    layer = armed()
    beyond_max = Feedback(2.1, 42.0, 0.0)
    out = layer.decide(0.0, duty(0.2), beyond_max)
    assert out.safe and out.faults == Fault.JOINT_LIMIT and 'joint range' in out.reason
    assert not layer.decide(0.0, duty(-0.2), beyond_max).safe
    below_min = Feedback(-2.1, 42.0, 0.0)
    assert layer.decide(0.0, duty(-0.2), below_min).safe
    assert not layer.decide(0.0, duty(0.2), below_min).safe


def test_joint_range_respects_the_rotor_direction():
    limits = SafetyLimits(**{**LIMITS.__dict__, 'rotor_direction': -1})
    layer = armed(limits)
    beyond_max = Feedback(2.1, 42.0, 0.0)
    assert layer.decide(0.0, duty(-0.2), beyond_max).safe  # negative duty drives theta_j up
    assert not layer.decide(0.0, duty(0.2), beyond_max).safe


def test_wiring_guard_latches_beyond_the_cable_budget():
    layer = armed()
    decision = layer.decide(0.0, duty(-0.2), Feedback(3.2, 42.0, 0.0))
    assert decision.safe and decision.faults & Fault.JOINT_LIMIT
    assert 'wiring guard' in decision.reason
    assert layer.decide(0.0, duty(-0.2), Feedback(2.5, 42.0, 0.0)).safe  # latched
    assert layer.arm(True, calibrated=True)[0]
    # re-armed beyond the joint range: only the inward command drives
    assert not layer.decide(0.0, duty(-0.2), Feedback(2.5, 42.0, 0.0)).safe


def test_modes_the_board_cannot_run_and_non_finite_setpoints_are_refused():
    layer = armed()
    assert 'not a board mode' in layer.decide(0.0, CommandRequest(4, 1.0), OK).reason
    assert layer.decide(0.0, duty(math.nan), OK).safe


def test_uncalibrated_boards_do_not_arm_unless_allowed():
    ok, message = SafetyLayer(LIMITS).arm(True, calibrated=False)
    assert not ok and 'not calibrated' in message
    assert SafetyLayer(LIMITS, allow_uncalibrated=True).arm(True, calibrated=False)[0]


def test_trips_are_counted_by_reason():
    layer = armed()
    layer.decide(1.0, duty(0.1, at=0.0), OK)
    layer.decide(1.0, duty(0.1, at=0.0), OK)
    layer.set_estop(True)
    layer.decide(1.0, duty(0.1, at=1.0), OK)
    assert layer.trips == {'timeout': 2, 'estop': 1}


@pytest.mark.parametrize(
    ('field', 'value', 'match'),
    [
        ('max_duty', 1.5, r'max_duty = 1.5 is out of range: allowed \[0, 1\]'),
        ('command_timeout', 0.0, 'command_timeout = 0.0 is out of range'),
        ('joint_min', 3.0, 'joint_min = 3.0 must be < joint_max'),
        ('rotor_direction', 0, 'rotor_direction = 0'),
    ],
)
def test_impossible_limits_are_refused_with_their_range(field, value, match):
    with pytest.raises(ConfigError, match=match):
        SafetyLimits(**{**LIMITS.__dict__, field: value})


def test_a_stalled_node_clock_does_not_keep_a_command_fresh():
    # use_sim_time with a paused /clock: node time stands still, the wall clock does not
    layer = armed()
    command = CommandRequest(Mode.DUTY, 0.3, received=5.0, received_wall=100.0)
    assert not layer.decide(5.0, command, OK, now_wall=100.04).safe
    stale = layer.decide(5.0, command, OK, now_wall=100.06)
    assert stale.safe and stale.faults == Fault.COMMAND_TIMEOUT and 'wall clock' in stale.reason
    assert not layer.decide(5.0, duty(0.3, at=5.0), OK, now_wall=1e9).safe  # wall time unknown


def test_the_overvoltage_trip_stays_within_the_boards_48_volt_rating():
    """The boards' drivers take no more than 48 V (thesis 4.7): a trip above cannot be set."""
    from dataclasses import replace

    from jimi_driver.driver_core import DriverSettings

    assert DriverSettings().overvoltage == 46.0  # 4 V over the 42 V bus, 2 V under the rating
    with pytest.raises(ConfigError, match=r"overvoltage = 50.0 V is above the boards' rating"):
        DriverSettings(overvoltage=50.0)
    with pytest.raises(ConfigError, match=r'overvoltage = 48.5 is out of range: allowed \[1, 48'):
        replace(LIMITS, overvoltage=48.5)
    assert replace(LIMITS, overvoltage=48.0).overvoltage == 48.0
