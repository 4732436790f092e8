"""The controller on a robot that is not its model, on the HypoSEAs (scenarios.model_error):
every leg link's mass and inertia and the torso's inertia off by up to +-10 %, the torso's
mass by up to +-15 % and its CoM by up to +-3 cm along its axis (thesis 8.2: the lab moves
the battery and the laptop), the controller keeping the description's values."""

import secrets

import numpy as np
import pytest

from jimi_control.controller import CentroidalController
from jimi_description.params import load_robot
from jimi_sim.scenarios import (
    LINK_ERROR,
    TORSO_COM_ERROR,
    TORSO_MASS_ERROR,
    make_plant,
    model_error,
    plant_gains,
    robot_off_by,
    robot_off_its_model,
    run,
)


def test_robots_drawn_at_random_off_the_model_hop_50_hops_with_the_foot_pinned():
    """The foot pinned where it lands (friction_slip off). With sliding simulated about one
    draw in ten falls: a light landing slides and the foot slides on through the stance
    (docs/CONTROL.md); the worst corner below is run with sliding."""
    seed = secrets.randbelow(1 << 31)  # a new draw each run; the seed reproduces it
    for k in range(2):
        out = model_error('jimi_sim_hyposea', 'as_built', seed + k, friction_slip=False)
        replay = (
            'python -m jimi_sim.scenarios model_error --plant jimi_sim_hyposea '
            f'--robot as_built --seed {seed + k} --friction-slip off'
        )
        assert out['hopped'], (out['reason'], out['hops'], replay)


def test_the_worst_corner_of_the_bounds_hops_50_hops():
    """Torso heavier and its CoM nearer the hip, legs heavier (the fewest hops of the
    corners: the draws that fell before the HypoSEA Raibert gain had the CoM low)."""
    model = load_robot('as_built')
    truth = robot_off_by(
        model,
        mass={'body': TORSO_MASS_ERROR, 'thigh': LINK_ERROR, 'shank': LINK_ERROR},
        inertia=dict.fromkeys(('body', 'thigh', 'shank'), LINK_ERROR),
        com_shift=-TORSO_COM_ERROR,
    )
    ctrl = CentroidalController(model, plant_gains('jimi_sim_hyposea'))
    res = run(make_plant('jimi_sim_hyposea', truth), ctrl, duration=0.55 * 53)
    assert not res.fallen, res.reason
    assert len(res.hops) >= 50


def test_a_draw_stays_within_its_bounds():
    model = load_robot('as_built')
    for seed in range(20):
        t = robot_off_its_model(model, np.random.default_rng(seed))
        assert abs(t.body.mass / model.body.mass - 1) <= TORSO_MASS_ERROR
        assert abs(t.body.a - model.body.a) <= TORSO_COM_ERROR
        assert t.body.length == pytest.approx(model.body.length)  # the CoM moved, not the joints
        for name in ('thigh', 'shank'):
            link, ref = getattr(t, name), getattr(model, name)
            assert abs(link.mass / ref.mass - 1) <= LINK_ERROR
            assert abs(link.inertia / ref.inertia - 1) <= LINK_ERROR
            assert (link.a, link.b) == (ref.a, ref.b)
