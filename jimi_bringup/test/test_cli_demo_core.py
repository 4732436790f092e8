"""The demo's pure core (synthetic HypoSEA motion, stream check) and its nodes' parameters."""

import math

import numpy as np
import pytest
import rclpy
from rclpy.context import Context
from rclpy.exceptions import InvalidParameterValueException
from rclpy.parameter import Parameter

from jimi_bringup.demo_nodes import DemoSignal, Listener, StreamCheck, Talker
from jimi_description.hyposea import spring_torque
from jimi_description.params import load_robot

KNEE = load_robot().actuators['knee']


def test_signal_obeys_the_hyposea_kinematics_and_spring_law() -> None:
    sig = DemoSignal(0.5, 2.0, KNEE)
    for t in np.linspace(0.0, 1.0, 37):
        theta_r, theta_e, theta_j, tau = sig.state(float(t))
        # thesis 4.31: theta_j = (theta_r / G_er - theta_e) / G_je
        assert theta_j == pytest.approx((theta_r / KNEE.G_er - theta_e) / KNEE.G_je, abs=1e-12)
        assert theta_j == pytest.approx(0.5 * math.sin(2 * math.pi * 2.0 * t), abs=1e-12)
        # the spring torque is the (4.4) torque of the deflection, odd in theta_e
        assert tau == pytest.approx(float(spring_torque(theta_e, KNEE)))
        assert sig.state(float(t))[3] * theta_e >= 0.0


def test_signal_refuses_parameters_out_of_range() -> None:
    with pytest.raises(ValueError, match=r'parameter amplitude = 2\.0 rad is outside \[0, 1\.5\]'):
        DemoSignal(2.0, 1.0, KNEE)
    with pytest.raises(ValueError, match=r'parameter frequency = -1\.0 Hz'):
        DemoSignal(0.1, -1.0, KNEE)


def test_stream_check_counts_gaps_wraps_and_inconsistent_messages() -> None:
    check = StreamCheck(KNEE)
    sig = DemoSignal(0.3, 1.0, KNEE)
    seqs = [2**32 - 2, 2**32 - 1, 0, 1, 4, 5]  # wraps at 2^32, then misses 2 and 3
    for i, seq in enumerate(seqs):
        theta_r, theta_e, theta_j, _ = sig.state(0.01 * i)
        assert check.add(seq, theta_r, theta_e, theta_j)
    assert (check.received, check.gaps, check.inconsistent) == (6, 2, 0)
    assert not check.add(6, 1.0, 0.0, 1.0)  # theta_j should be 1 / G_er
    assert not check.add(7, 0.0, 0.0, math.nan)
    assert check.inconsistent == 2
    check.add(3, 0.0, 0.0, 0.0)  # a late (reordered) message is not a gap
    assert check.gaps == 2


@pytest.fixture
def context(ros_domain_id: int):
    ctx = Context()
    rclpy.init(context=ctx)
    yield ctx
    ctx.try_shutdown()


def test_talker_refuses_bad_parameters_naming_them(context: Context) -> None:
    with pytest.raises(InvalidParameterValueException, match='rate'):
        Talker(context=context, parameter_overrides=[Parameter('rate', value=5000.0)])
    with pytest.raises(ValueError, match=r"parameter actuator = 'ankle' is not one of"):
        Talker(context=context, parameter_overrides=[Parameter('actuator', value='ankle')])
    with pytest.raises(ValueError, match=r'parameter count = -3 must be >= 0'):
        Talker(context=context, parameter_overrides=[Parameter('count', value=-3)])
    with pytest.raises(ValueError, match=r"parameter actuator = 'x'"):
        Listener(context=context, parameter_overrides=[Parameter('actuator', value='x')])


def test_talker_stops_after_count_and_waits_for_subscribers(context: Context) -> None:
    talker = Talker(
        context=context,
        parameter_overrides=[Parameter('count', value=3), Parameter('wait_subscribers', value=1)],
    )
    try:
        talker.tick()
        assert talker.sent == 0  # nobody listens yet
        talker.wait_subscribers = 0
        for _ in range(5):
            talker.tick()
        assert talker.sent == 3
    finally:
        talker.destroy_node()
