import math

import numpy as np
import pytest

from jimi_control.dynamics import SELECTION, RobotDynamics
from jimi_control.flight import (
    flight_sigma,
    flight_torques,
    foot_placement_angle,
    leg_from_polar,
    leg_polar_state,
    polar_leg_acceleration,
    swing_trajectory,
    time_to_touchdown,
    touchdown_com_height,
)
from jimi_description.params import load_robot

G = 9.81


def test_time_to_touchdown_solves_the_ballistic_equation_5_13():
    for z, zdot, z_td in [(0.8, 1.2, 0.7), (0.75, -0.5, 0.7), (0.7, 0.0, 0.7), (0.9, 0.0, 0.6)]:
        t = time_to_touchdown(z, zdot, z_td, G)
        assert t is not None and t >= 0
        assert z + zdot * t - 0.5 * G * t * t == pytest.approx(z_td, abs=1e-12)
    # below the touch-down height and rising too slowly to come back through it
    assert time_to_touchdown(0.5, 0.1, 0.7, G) is None


def test_touchdown_height_5_12():
    assert touchdown_com_height(0.7, 0.0) == pytest.approx(0.7)
    assert touchdown_com_height(0.7, 0.3, ground=0.1) == pytest.approx(0.1 + 0.7 * math.cos(0.3))


def test_sigma_runs_from_0_to_pi():
    assert flight_sigma(0.0, 0.3) == 0.0
    assert flight_sigma(0.15, 0.3) == pytest.approx(math.pi / 2)
    assert flight_sigma(1.0, 0.3) == math.pi
    assert flight_sigma(0.1, 0.0) == math.pi


def test_swing_meets_its_boundary_conditions_and_retracts():
    args = dict(angle_lo=-0.2, angle_td=0.15, length_lo=0.73, length_td=0.68, retraction=0.08)
    start = swing_trajectory(0.0, 10.0, **args)
    end = swing_trajectory(math.pi, 10.0, **args)
    mid = swing_trajectory(math.pi / 2, 10.0, **args)
    assert (start.angle, start.length) == pytest.approx((-0.2, 0.73))
    assert (end.angle, end.length) == pytest.approx((0.15, 0.68))
    assert (start.angle_rate, start.length_rate, end.angle_rate) == pytest.approx((0, 0, 0))
    assert end.length_rate == pytest.approx(0.0, abs=1e-12)
    assert mid.length == pytest.approx((0.73 + 0.68) / 2 - 0.08)


def test_swing_derivatives_are_consistent():
    args = dict(angle_lo=-0.2, angle_td=0.15, length_lo=0.73, length_td=0.68, retraction=0.08)
    rate, h = 11.0, 1e-6
    for sigma in np.linspace(0.1, 3.0, 7):
        p = swing_trajectory(sigma, rate, **args)
        a = swing_trajectory(sigma + rate * h, rate, **args)
        b = swing_trajectory(sigma - rate * h, rate, **args)
        assert p.angle_rate == pytest.approx((a.angle - b.angle) / (2 * h), rel=1e-5, abs=1e-7)
        assert p.length_rate == pytest.approx((a.length - b.length) / (2 * h), rel=1e-5, abs=1e-7)
        assert p.angle_acc == pytest.approx(
            (a.angle_rate - b.angle_rate) / (2 * h), rel=1e-4, abs=1e-5
        )
        assert p.length_acc == pytest.approx(
            (a.length_rate - b.length_rate) / (2 * h), rel=1e-4, abs=1e-5
        )


def test_polar_acceleration_matches_differentiating_the_polar_map():
    rng = np.random.default_rng(2)
    h = 1e-5
    for _ in range(10):
        th, length, thd, ld, thdd, ldd = rng.uniform(-1, 1, 6)
        length += 1.0

        def r_of(t, c=(th, length, thd, ld, thdd, ldd)):
            tt = c[0] + c[2] * t + 0.5 * c[4] * t * t
            ll = c[1] + c[3] * t + 0.5 * c[5] * t * t
            return np.array([ll * math.sin(tt), -ll * math.cos(tt)])

        r, r_dot = r_of(0.0), (r_of(h) - r_of(-h)) / (2 * h)
        acc_fd = (r_of(h) - 2 * r_of(0.0) + r_of(-h)) / (h * h)
        np.testing.assert_allclose(polar_leg_acceleration(r, r_dot, thdd, ldd), acc_fd, atol=1e-4)
        got = leg_polar_state(r, r_dot)
        assert got == pytest.approx((th, thd, length, ld), abs=1e-6)


def test_flight_inverse_dynamics_produces_the_desired_leg_acceleration():
    dyn = RobotDynamics(load_robot('design'))
    rng = np.random.default_rng(4)
    for _ in range(8):
        q = np.array([0.0, 1.0, rng.uniform(-0.3, 0.3), 0.5 + rng.uniform(-0.2, 0.2), -1.0])
        v = rng.uniform(-1, 1, 5)
        snap = dyn.snapshot(q, v)
        want = rng.uniform(-20, 20, 2)
        tau = flight_torques(snap, want, np.full(2, 1e4), damping=0.0)
        qdd = np.linalg.solve(snap.M, SELECTION.T @ tau - snap.h)  # forward dynamics (flight)
        J_r = snap.J_foot - snap.J_com
        got = J_r @ qdd + snap.Jdot_v_foot - snap.Jdot_v_com
        np.testing.assert_allclose(got, want, atol=1e-6)
        # and the CoM falls ballistically whatever the torques
        com_acc = snap.J_com @ qdd + snap.Jdot_v_com
        np.testing.assert_allclose(com_acc, [0.0, -9.81], atol=1e-9)


def test_foot_placement_neutral_point_and_correction():
    # at the commanded speed the foot lands at the neutral point v T_S / 2
    a = foot_placement_angle(1.0, 1.0, 0.2, 0.7, 0.1, 0.5)
    assert 0.7 * math.sin(a) == pytest.approx(0.1)
    # faster than commanded -> foot further ahead (decelerates)
    assert foot_placement_angle(1.2, 1.0, 0.2, 0.7, 0.1, 0.5) > a
    assert foot_placement_angle(50.0, 0.0, 0.2, 0.7, 0.1, 0.5) == pytest.approx(0.5)


def test_leg_from_polar_inverts_leg_polar_state():
    for polar in ((0.2, -1.5, 0.68, 0.9), (-0.4, 2.0, 0.55, -1.2)):  # [rad, rad/s, m, m/s]
        r, r_dot = leg_from_polar(*polar)
        assert leg_polar_state(r, r_dot) == pytest.approx(polar)
