"""The controller's acceptance in closed loop: the suite's simulator jimi_sim (ideal actuators) for
the long runs (it is the faster of the two plants), the controller's own harness for short ones.

The long runs are marked slow (they also run in CI); `python -m jimi_sim.scenarios ...` prints the
same figures for both plants (docs/CONTROL.md).
"""

import math

import numpy as np
import pytest

from jimi_control.controller import CentroidalController
from jimi_control.gains import offline_gains
from jimi_control.phase import Phase
from jimi_description.params import load_robot
from jimi_sim import scenarios
from jimi_sim.scenarios import make_plant, run

PLANT = 'jimi_sim'


def test_hops_in_place_in_the_harness_apex_near_command_and_no_cone_violation():
    robot = load_robot('design')
    ctrl = CentroidalController(robot, offline_gains())
    res = run(make_plant('harness', robot), ctrl, duration=7.0)
    assert not res.fallen, res.reason
    assert len(res.hops) >= 12
    apex = np.array([h.apex_height for h in res.hops[8:]])
    assert abs(apex.mean() - 0.10) < 0.01
    assert res.cone_violations_steady == 0
    assert abs(res.final_x) < 0.5  # in place: no runaway drift


@pytest.mark.slow
@pytest.mark.parametrize('robot', ['design', 'as_built'])
def test_100_consecutive_hops_in_place(robot):
    out = scenarios.hop_in_place(PLANT, robot, hops=100)
    assert not out['fallen'], out['reason']
    assert out['hops'] >= 100
    assert out['cone_violations_after_hop_10'] == 0


@pytest.mark.slow
@pytest.mark.parametrize('target', [0.05, 0.10, 0.15])
def test_apex_command_mean_of_20_hops_within_10_percent(target):
    out = scenarios.apex(PLANT, 'design', target)
    assert out['within_10pct'], out


@pytest.mark.slow
@pytest.mark.parametrize('target', [0.5, 1.1])
def test_forward_speed_mean_over_10_s_within_0_1_and_inside_the_cone(target):
    out = scenarios.speed(PLANT, 'design', target)
    assert out['within_0.1'], out
    # at 1.1 m/s this needs stance_lookahead: without it 3-4 lift-off steps leave the cone
    assert out['cone_violations_after_hop_10'] == 0, out


@pytest.mark.slow
def test_recovers_from_a_5_newton_second_push_within_5_hops():
    out = scenarios.push(PLANT, 'design', 5.0)
    assert out['recovered_within_5'], out


@pytest.mark.slow
@pytest.mark.parametrize('scale', [0.9, 1.1])
def test_still_hops_with_the_model_off_by_10_percent(scale):
    out = scenarios.hop_in_place(PLANT, 'design', hops=50, model_scale=scale)
    assert not out['fallen'], out['reason']
    assert out['hops'] >= 50


@pytest.mark.parametrize('delay', [4, 5])
def test_a_torque_delay_of_5_ms_is_survived_because_the_first_stance_only_catches_the_drop(delay):
    # The DDS chain delays the torques by several periods. With the full rocket rise in the
    # first stance the knee saturates and a 4 ms delay falls there (docs/CONTROL.md); with
    # first_stance_rise_scale = 0 (the default) 4 and 5 ms hop.
    robot = load_robot('design')
    gains = scenarios.plant_gains(PLANT)
    caught = run(make_plant(PLANT, robot), CentroidalController(robot, gains), 5.0, None, delay)
    assert not caught.fallen, caught.reason
    assert len(caught.hops) >= 8
    full = gains.with_updates({'first_stance_rise_scale': 1.0})
    pushed = run(make_plant(PLANT, robot), CentroidalController(robot, full), 5.0, None, delay)
    assert pushed.fallen and not pushed.hops, 'the full first rise no longer falls: test moot'


@pytest.mark.slow
def test_hops_onto_a_10_cm_step():
    out = scenarios.step_up(PLANT, 'design', 0.10)
    assert out['crossed_step'], out


def test_apex_record_matches_ballistics():
    """The reported apex is the CoM rise above lift-off: v_z(LO)^2 / 2g for a ballistic CoM."""
    robot = load_robot('design')
    ctrl = CentroidalController(robot)
    plant = make_plant('harness', robot)
    seen = {}

    def events(t, p, c):
        st = c.status
        if st.hop_count == 6 and 'vz' not in seen and st.phase == Phase.FLIGHT:
            from jimi_control.dynamics import RobotDynamics

            s = RobotDynamics(robot).snapshot(p.sim.q, p.sim.v)
            seen['vz'] = s.com_vel[1]
        if st.hop_count == 6 and st.phase == Phase.STANCE and 'apex' not in seen:
            seen['apex'] = st.apex_height

    run(plant, ctrl, duration=4.0, events=events)
    assert seen['apex'] == pytest.approx(seen['vz'] ** 2 / (2 * robot.plane_gravity), abs=3e-3)
    assert math.isfinite(seen['apex'])


def test_hops_in_jimi_sim_with_ideal_actuators():
    """The suite's simulator (RK4, root-found impacts, its own cone check) from its 'drop'."""
    robot = load_robot('design')
    ctrl = CentroidalController(robot, offline_gains())
    res = run(make_plant('jimi_sim', robot), ctrl, duration=6.0)
    assert not res.fallen, res.reason
    assert len(res.hops) >= 10
    assert res.cone_violations_steady == 0


def test_the_controller_at_333_hz_still_hops_on_the_hyposeas_and_at_125_hz_it_falls():
    """A controller slower than the 1 kHz plant and torque loops (its torques held between its
    steps): the margin the composed real-time graph leans on when it cannot run it at 1 kHz.
    (as_built, on its tilted backboard: 167 Hz still hops there.)"""
    fast = scenarios.hop_in_place('jimi_sim_hyposea', 'as_built', hops=12, control_every=3)
    assert not fast['fallen'], fast['reason']
    assert fast['hops'] >= 12 and fast['control_rate_hz'] == pytest.approx(1000.0 / 3)
    slow = scenarios.hop_in_place('jimi_sim_hyposea', 'as_built', hops=12, control_every=8)
    assert slow['fallen'] and slow['hops'] < 12, 'an 8 ms controller period no longer falls'


def test_hops_on_the_tilted_backboard_with_the_plant_and_the_controller_in_its_plane():
    """as_built leans on the backboard (theta_B ~ 0.267 rad, 7.2): the simulated HypoSEA robot
    and the controller's model both see g cos(theta_B) ~ 9.46 m/s^2, and it hops there."""
    robot = load_robot('as_built')
    plant = make_plant('jimi_sim_hyposea', robot)
    ctrl = CentroidalController(robot, offline_gains(hyposea=True))
    assert plant.sim.robot.plane_gravity == ctrl.gravity == robot.plane_gravity
    assert robot.plane_gravity == pytest.approx(9.81 * math.cos(0.2675), rel=1e-9)
    res = run(plant, ctrl, duration=0.55 * 18)
    assert not res.fallen, res.reason
    assert len(res.hops) >= 15
    apex = np.mean([h.apex_height for h in res.hops[5:]])
    assert apex == pytest.approx(ctrl.status.apex_height_target, rel=0.2)
