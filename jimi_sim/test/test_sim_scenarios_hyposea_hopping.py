"""Hopping in place with simulated HypoSEA actuators through our torque loop (jimi_sim plant).

`python -m jimi_sim.scenarios hop_in_place --plant jimi_sim_hyposea --hops 100` gives 112
hops, not fallen, 6 cm apex (design and as built) with the SEA overrides in
jimi_control.gains.SEA_GAINS (joint-space flight; 32-46 hops before it, 12 before
flight_damping); this test runs the first 30 hops so it stays under ~15 s.
"""

from __future__ import annotations

import numpy as np
import pytest

from jimi_control.controller import CentroidalController
from jimi_control.gains import SEA_GAINS, offline_gains
from jimi_control.phase import Phase
from jimi_description.params import load_robot
from jimi_sim import scenarios

MIN_HOPS = 30


def test_hyposea_plant_hops_in_place_without_falling():
    robot = load_robot('design')
    ctrl = CentroidalController(robot, offline_gains(hyposea=True))
    plant = scenarios.make_plant('jimi_sim_hyposea', robot)
    res = scenarios.run(plant, ctrl, duration=0.55 * (MIN_HOPS + 3))
    assert len(res.hops) >= MIN_HOPS, (len(res.hops), res.reason)
    assert not res.fallen, res.reason
    # the apex settles on the SEA gait's command (6 cm; measured 6.01 +- 0.08 cm over 100 hops)
    apex = np.array([h.apex_height for h in res.hops[10:]])
    target = SEA_GAINS['apex_height']
    assert np.all(np.abs(apex - target) < 0.1 * target), apex
    # The plant slides the foot where sticking would leave the cone: what slides there is
    # are grazes at lift-off (measured: about one per hop, 4.5 um median, 0.09 mm at most).
    assert res.slips is not None, 'the HypoSEA plant must simulate sliding'
    assert all(s.distance < 0.5e-3 for s in res.slips), max(s.distance for s in res.slips)


@pytest.mark.parametrize('knee_sign', [1.0, -1.0])
def test_joint_space_flight_ik_reaches_the_leg_target_on_its_knee_branch(knee_sign):
    """The flight IK of `flight_joint_kp` puts foot - CoM on the target within three control
    steps and never crosses the straight knee, whichever branch it starts from."""
    robot = load_robot('design')
    ctrl = CentroidalController(robot, offline_gains(hyposea=True))
    ctrl._knee_sign = knee_sign
    q = np.array([0.0, 0.9, 0.05, 0.3, -0.6 * knee_sign])  # starts on the other branch
    snap = ctrl.dyn.snapshot(q, np.zeros(5))
    for length, angle in ((0.68, 0.0), (0.62, 0.2), (0.72, -0.15)):
        target = np.array([length * np.sin(angle), -length * np.cos(angle)])
        for _ in range(3):  # up to 4 Newton steps per control step, warm-started
            hip, knee = ctrl._flight_ik(snap, target)
        assert knee * knee_sign >= 0.05
        reached = q.copy()
        reached[[3, 4]] = hip, knee
        leg, _ = ctrl.dyn.leg_kinematics(reached)
        np.testing.assert_allclose(leg, target, atol=1e-5)


def test_sea_overrides_damp_the_flight_inverse_dynamics():
    # Undamped (1e-3), the near-straight leg after lift-off asks for bang-bang +-75 N m.
    assert SEA_GAINS['flight_damping'] >= 1.0


LIFTOFF_GAINS = {'liftoff_taper_force': 100.0, 'liftoff_taper_end_force': 30.0}


def _lift_off_slides(updates: dict[str, float]) -> tuple[scenarios.RunResult, list[float]]:
    """15 hops in place on the design robot: the run and its slides after hop 10 [m]."""
    robot = load_robot('design')
    gains = offline_gains(hyposea=True).with_updates(updates)
    plant = scenarios.make_plant('jimi_sim_hyposea', robot)
    res = scenarios.run(plant, CentroidalController(robot, gains), duration=0.55 * 15)
    assert res.slips is not None
    return res, [s.distance for s in res.slips if s.start >= res.steady_from]


def test_the_push_off_taper_and_the_hip_hold_leave_no_more_than_grazes_at_lift_off():
    """At push-off the hip turns at ~7 rad/s and its back-EMF leaves little voltage to raise
    its torque: an F_x still asked at the lift-off request stays while the knee unloads the
    foot, which slides. With F_x faded out before (the taper) and the hip held until the foot
    is off, what is left is the instant of lift-off itself (F ~0.1 N, well under 1 um)."""
    plain, plain_slides = _lift_off_slides({})
    both, both_slides = _lift_off_slides({**LIFTOFF_GAINS, 'liftoff_hip_hold': 0.008})
    hold_only, hold_slides = _lift_off_slides({'liftoff_hip_hold': 0.008})
    for res in (plain, both, hold_only):
        assert not res.fallen, res.reason
    assert sum(d > 1e-6 for d in plain_slides) >= 3, plain_slides  # [m]
    assert sum(d > 1e-6 for d in hold_slides) >= 3, hold_slides  # the hold alone: not enough
    assert both_slides and max(both_slides) < 1e-6, both_slides


def test_the_hip_hold_keeps_the_stance_hip_torque_until_the_foot_is_off():
    """liftoff_hip_hold: from the lift-off request the hip command is the last stance one while
    the foot still carries load (estimated F_z > 0), for at most the hold; then the swing."""
    hold = 0.008  # [s]
    robot = load_robot('design')
    gains = offline_gains(hyposea=True).with_updates({'liftoff_hip_hold': hold})
    ctrl = CentroidalController(robot, gains)
    ctrl.arm(True)
    plant = scenarios.make_plant('jimi_sim_hyposea', robot)
    steps = []  # (t [s], phase, hip command [N m], estimated F_z [N])
    for _ in range(1600):
        state = plant.state()
        tau, status = ctrl.step(plant.t, state)
        steps.append((plant.t, status.phase, float(tau[0]), float(state.grf[1])))
        plant.apply(tau, scenarios.CONTROL_DT)
    liftoffs = [k for k in range(1, len(steps)) if steps[k][1] != steps[k - 1][1]]
    liftoffs = [k for k in liftoffs if steps[k][1] == Phase.FLIGHT and k > 100]
    assert len(liftoffs) >= 2
    for k in liftoffs:
        stance_hip = steps[k - 1][2]
        held = 0
        while steps[k + held][3] > 0.0 and steps[k + held][0] - steps[k][0] < hold:
            assert steps[k + held][2] == stance_hip
            held += 1
        assert held >= 1  # the foot was still loaded at the request
        assert steps[k + held][2] != stance_hip  # then the swing's own hip torque


def _forward(swing_lead: float) -> scenarios.RunResult:
    """0.5 m/s on the design robot (ramped in over 1.5-6.5 s, as `scenarios.speed`), 12 s."""
    robot = load_robot('design')
    gains = offline_gains(hyposea=True).with_updates({'swing_lead': swing_lead})
    ctrl = CentroidalController(robot, gains)

    def ramp(t, _plant, c):
        c.set_speed_target(0.5 * min(max(t - 1.5, 0.0) / 5.0, 1.0))

    return scenarios.run(scenarios.make_plant('jimi_sim_hyposea', robot), ctrl, 12.0, ramp)


def test_forward_hopping_lands_inside_the_cone_with_the_swing_lead():
    """A series-elastic leg lags its swing: planned to end at the touch-down, at 0.5 m/s it
    lands still swinging forward and the impact slides at the cone's edge (or leaves it).
    Ending the swing early (SEA_GAINS swing_lead) lands every hop inside the cone."""
    lead, late = _forward(SEA_GAINS['swing_lead']), _forward(0.0)
    for res in (lead, late):
        assert not res.fallen, res.reason
        assert res.mean_speed(8.0, 12.0) > 0.35  # [m/s] it hops forward
    assert lead.cone_violations_steady == 0
    assert late.cone_violations_steady >= 5, late.cone_violations_steady
    # what still slides is the lift-off graze; the late swing's landings slid until they stuck
    assert {s.ended_by for s in lead.slips if s.start >= lead.steady_from} == {'liftoff'}
    assert sum(s.ended_by == 'stick' for s in late.slips if s.start >= late.steady_from) >= 5


def test_a_longer_landing_hold_keeps_the_landed_foot_down_at_an_8_cm_apex():
    """At an 8 cm apex in place the springs still hold the swing's torques at the impact and
    lift the landed foot off again; it re-touches ~1 ms later with ~0.001 N s, outside the
    cone. The landing torques from 12 ms before the touch-down (landing_hold) keep it down."""
    robot = load_robot('as_built')

    def hop(landing_hold: float) -> scenarios.RunResult:
        gains = offline_gains(hyposea=True).with_updates({'landing_hold': landing_hold})
        ctrl = CentroidalController(robot, gains)
        ctrl.set_apex_target(0.08)
        return scenarios.run(scenarios.make_plant('jimi_sim_hyposea', robot), ctrl, 0.55 * 25)

    held, plain = hop(0.012), hop(0.0)
    for res in (held, plain):
        assert not res.fallen, res.reason
    assert plain.cone_violations_steady >= 3, plain.cone_violations_steady
    assert held.cone_violations_steady == 0
