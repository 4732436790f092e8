"""Error contracts: settings, initial states and inputs are refused with names and ranges."""

import math

import pytest

from jimi_description.params import load_robot
from jimi_sim.errors import SimConfigError, SimInputError, SimStateError
from jimi_sim.physics import Box, SimConfig, SimState, Simulator, TerrainConfig


@pytest.fixture(scope='module')
def robot():
    return load_robot('design')


@pytest.mark.parametrize(
    ('changes', 'message'),
    [
        ({'dt': 0.5}, r'dt = 0\.5 is out of range: allowed \[1e-06, 0\.02\]'),
        ({'contact': 'mud'}, r"contact = 'mud': allowed \['rigid', 'soft'\]"),
        ({'actuators': 'hydraulic'}, r'actuators = .hydraulic.'),
        ({'substeps': 0}, r'substeps = 0 is out of range'),
        ({'dt': math.nan}, r'dt = nan: expected a finite number'),
    ],
)
def test_bad_settings_name_the_setting_value_and_range(robot, changes, message):
    with pytest.raises(SimConfigError, match=message):
        Simulator(robot, SimConfig(**changes))


def test_from_dict_refuses_unknown_keys_and_builds_nested_parts():
    with pytest.raises(SimConfigError, match=r"unknown simulator setting\(s\) \['colour'\]"):
        SimConfig.from_dict({'colour': 'red'})
    cfg = SimConfig.from_dict(
        {'terrain': {'boxes': [{'x_min': 0.5, 'x_max': 1.0, 'height': 0.15}]}}
    )
    assert cfg.terrain.height(0.7) == 0.15 and cfg.terrain.height(1.2) == 0.0
    with pytest.raises(SimConfigError, match=r'terrain\.boxes\[0\]\.x_max'):
        SimConfig(terrain=TerrainConfig((Box(1.0, 0.5, 0.1),))).validate()


def test_unknown_initial_state_and_floating_stance_are_refused(robot):
    sim = Simulator(robot)
    with pytest.raises(SimConfigError, match=r"initial_state = 'moon': allowed \["):
        sim.reset('moon')
    with pytest.raises(SimStateError, match=r'stance initial state has the foot at z = 0\.5'):
        sim.reset(SimState(q=(0.0, 1.2, 0.0, 0.0, 0.0), contact='stance'))
    assert set(sim.initial_state_names) >= {'standing', 'drop'}


def test_bad_inputs_are_refused_and_leave_the_state_alone(robot):
    sim = Simulator(robot)
    before = sim.x
    with pytest.raises(SimInputError, match=r"must map \['hip', 'knee'\]"):
        sim.step({'hip': 1.0})
    with pytest.raises(SimInputError, match='finite'):
        sim.step({'hip': math.inf, 'knee': 0.0})
    with pytest.raises(SimInputError, match=r'push duration = -1'):
        sim.push(1.0, 0.0, duration=-1.0)
    assert (sim.x == before).all() and sim.t == 0.0


def test_hyposea_needs_actuator_parameters(robot):
    from dataclasses import replace

    bare = replace(robot, actuators={})
    with pytest.raises(SimConfigError, match=r"needs actuator parameters for \['hip', 'knee'\]"):
        Simulator(bare, SimConfig(actuators='hyposea'))
