"""The bring-up harness (HarnessConfig): the robot hangs where it was reset, its leg swings
free under the motors, the foot stays clear of the ground and every joule is accounted for."""

import math

import pytest

from jimi_description.params import load_robot
from jimi_sim.errors import SimConfigError
from jimi_sim.physics import EventKind, SimConfig, Simulator
from jimi_sim.physics.config import HarnessConfig


@pytest.fixture(scope='module')
def robot():
    return load_robot('as_built')


def test_the_hung_robot_swings_its_leg_and_keeps_its_height_and_its_energy_books(robot):
    sim = Simulator(robot, SimConfig(actuators='hyposea', harness=HarnessConfig(enabled=True)))
    sim.reset('hung')
    z0 = sim._torso_com()[1]
    e0 = sim.energies()
    hips, knees, heights = [], [], []
    for k in range(4000):  # 4 s of 1.3 / 2.1 Hz voltage tones: the joints swing
        t = k * 1e-3
        sim.step({'hip': 6.0 * math.sin(2 * math.pi * 1.3 * t),
                  'knee': 6.0 * math.sin(2 * math.pi * 2.1 * t + 1.0)})  # fmt: skip
        hips.append(sim.q[3])
        knees.append(sim.q[4])
        heights.append(sim._torso_com()[1])
        assert sim.foot_position()[1] > 0.02  # the foot never reaches the ground
    assert max(hips) - min(hips) > 0.3 and max(knees) - min(knees) > 0.3
    assert max(abs(z - z0) for z in heights) < 0.03  # the shock cord gives a little [m]
    assert not [e for e in sim.events if e.kind in (EventKind.TOUCHDOWN, EventKind.FALL)]
    e1 = sim.energies()
    moved = e1.work_in - e0.work_in + e1.dissipated - e0.dissipated + 1.0  # [J] through it
    assert e1.balance - e0.balance == pytest.approx(0.0, abs=5e-3 * moved)


def test_without_motors_the_hung_robot_settles_at_its_reset_height(robot):
    sim = Simulator(robot, SimConfig(actuators='ideal', harness=HarnessConfig(enabled=True)))
    sim.reset('hung')
    z0 = sim._torso_com()[1]
    for _ in range(5000):
        sim.step({'hip': 0.0, 'knee': 0.0})
    _, z, _, vz = sim._torso_com()
    assert z == pytest.approx(z0, abs=2e-3) and abs(vz) < 1e-2
    assert abs(sim.q[2]) < 0.02  # the harness keeps the torso upright [rad]


def test_harness_settings_are_checked():
    with pytest.raises(SimConfigError, match=r'harness\.stiffness'):
        SimConfig(harness=HarnessConfig(enabled=True, stiffness=1.0)).validate()
    config = SimConfig.from_dict({'harness': {'enabled': True, 'damping': 80.0}})
    assert config.harness.enabled and config.harness.damping == 80.0
