"""Hopping in place with simulated HypoSEA actuators through our torque loop (jimi_sim plant).

`python -m jimi_control.scenarios hop_in_place --plant jimi_sim_hyposea --hops 100` gives 34-46
hops (design robot; where it falls is chaotic) with the SEA overrides in scenarios.SEA_GAINS
(12 before flight_damping); this test asserts a margin below that so it stays under ~15 s.
"""

from __future__ import annotations

import pytest

pytest.importorskip('jimi_sim')

from jimi_control import scenarios
from jimi_control.controller import CentroidalController
from jimi_description.params import load_robot

MIN_HOPS = 30


def test_hyposea_plant_hops_in_place_without_falling():
    robot = load_robot('design')
    ctrl = CentroidalController(robot, scenarios._offline_gains('jimi_sim_hyposea'))
    plant = scenarios.make_plant('jimi_sim_hyposea', robot)
    res = scenarios.run(plant, ctrl, duration=0.55 * (MIN_HOPS + 3))
    assert len(res.hops) >= MIN_HOPS, (len(res.hops), res.reason)


def test_sea_overrides_damp_the_flight_inverse_dynamics():
    # Undamped (1e-3), the near-straight leg after lift-off asks for bang-bang +-75 N m.
    assert scenarios.SEA_GAINS['flight_damping'] >= 1.0
