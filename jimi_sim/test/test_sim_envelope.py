"""The hopping envelope search (jimi_sim.envelope): a point inside hops at its command and
says which limit it uses most; a point beyond the robot's reach fails and names the limit
its attempt ran into."""

import pytest

from jimi_description.params import load_robot
from jimi_sim.envelope import LIMITS, evaluate, main


@pytest.fixture(scope='module')
def robot():
    return load_robot('as_built')


def test_a_point_inside_the_envelope_hops_at_its_command(robot):
    point = evaluate(robot, apex=0.06, speed=0.0, duration=8.0)
    assert point.hopped and point.cone_violations >= 0
    assert point.apex == pytest.approx(0.06, rel=0.15)  # [m]
    assert abs(point.speed) < 0.05  # [m/s] in place
    assert set(point.utilization) == set(LIMITS)
    assert all(0.0 <= u < 3.0 for u in point.utilization.values()), point.utilization
    assert point.utilization['spring torque'] > 0.5  # stance loads the springs
    joint, _, limit = point.binding.partition(' ')
    assert (joint in ('hip', 'knee') and limit in LIMITS) or point.binding == 'controller'


def test_a_point_beyond_reach_fails_and_names_what_it_ran_into(robot):
    point = evaluate(robot, apex=0.14, speed=0.0, duration=6.0)
    assert not point.hopped and point.fallen and point.reason
    assert point.binding  # a '<joint> <limit>', or 'controller' when no limit was near


def test_the_command_refuses_a_run_too_short_to_settle(capsys):
    with pytest.raises(SystemExit):
        main(['--duration', '1'])
    assert 'needs at least 2 s' in capsys.readouterr().err


def test_a_3_ms_state_to_torque_delay_keeps_the_hyposeas_hopping(robot):
    """The floor of the loop's delay margin on the HypoSEAs (docs/CONTROL.md measures
    the margin itself, 6 ms, with 100 hops per delay)."""
    from jimi_control.controller import CentroidalController
    from jimi_sim.scenarios import make_plant, plant_gains, run

    plant = make_plant('jimi_sim_hyposea', robot)
    ctrl = CentroidalController(robot, plant_gains('jimi_sim_hyposea'))
    result = run(plant, ctrl, duration=17.0, delay_steps=3)
    assert not result.fallen, result.reason
    assert len(result.hops) >= 28


def test_settled_after_counts_the_hops_before_three_in_the_band():
    from jimi_sim.scenarios import Hop, settled_after

    def hops(apexes):
        return [Hop(float(k), a, 0.0) for k, a in enumerate(apexes)]

    assert settled_after(hops([0.02, 0.05, 0.06, 0.061, 0.059]), 0.06, 0.0) == 2
    assert settled_after(hops([0.06, 0.06, 0.03, 0.06]), 0.06, 0.0) is None  # never 3 in a row
    assert settled_after(hops([0.06, 0.06, 0.06]), 0.06, 0.5) is None  # speed off by 0.5 m/s


def test_apex_and_speed_command_steps_while_hopping_on_the_hyposeas():
    """COMMAND_STEPS across the envelope, as built: no fall over the 48 s; the steps up to
    8 cm and into 0.2-0.3 m/s settle within 5 hops (docs/CONTROL.md has the ones that do
    not: down to 4 cm, 0.45 m/s, and back to 0 m/s from it)."""
    from jimi_sim.scenarios import command_steps

    out = command_steps('jimi_sim_hyposea', 'as_built')
    assert not out['fallen'], out['reason']
    steps = {(s['apex_m'], s['speed_m_s'], s['at_s']): s for s in out['steps']}
    for key in ((0.08, 0.0, 6.0), (0.06, 0.3, 18.0), (0.06, 0.0, 24.0), (0.08, 0.2, 30.0)):
        settled = steps[key]['settled_after_hops']
        assert settled is not None and settled <= 5, steps[key]


@pytest.mark.parametrize('height', [0.10, -0.10])
def test_a_10_cm_step_up_or_down_is_hopped_over_on_the_hyposeas_with_the_foot_pinned(height):
    """As built on jimi_sim_hyposea at an 8 cm apex and 0.3 m/s (scenarios.STEP_GAIT), the
    foot pinned where it lands (friction_slip off). With sliding simulated the step up
    depends on where the foot meets the step's edge: half the speeds near this one fall
    (docs/CONTROL.md)."""
    from jimi_sim.scenarios import step_up

    out = step_up('jimi_sim_hyposea', 'as_built', height, friction_slip=False)
    assert not out['fallen'], out['reason']
    assert out['crossed_step'] and out['hops'] >= 50, out
