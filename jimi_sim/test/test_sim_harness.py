"""The bring-up harness (HarnessConfig): the robot hangs where it was reset, its leg swings
free under the motors, the foot stays clear of the ground and every joule is accounted for;
sysid_exciter's excitation through the torque loops stays in its limits there."""

import math

import numpy as np
import pytest

from jimi_control.excitation import Excitation, ExcitationSettings, JointSample
from jimi_control.hyposea_torque import MODE_DISABLED, ActuatorMeasurement, HypoSeaTorqueController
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


def test_the_hung_robot_is_excited_within_its_limits_through_the_torque_loops(robot):
    """jimi_sim's HypoSEAs in the harness, the torque loops at 1 kHz, the guard on the exact
    joint state: the joints stay in range (plus what their momentum carries past a cut) and
    below the speed limit (plus the same), and the springs deflect over about the 0.5 rad
    the identification asks for."""
    sim = Simulator(robot, SimConfig(actuators='hyposea', harness=HarnessConfig(enabled=True)))
    sim.reset('hung')
    settings = ExcitationSettings(duration=8.0, fade=1.0)  # 20 N m, 0.2 rad margin
    ex = Excitation(settings)
    loops = {n: HypoSeaTorqueController(robot.actuators[n]) for n in ('hip', 'knee')}
    angles, speeds, deflections = [], [], []
    for _ in range(8000):
        truth = [sim.actuator_truth(n) for n in ('hip', 'knee')]
        joints = tuple(
            JointSample(a.joint_angle, a.joint_velocity, a.spring_deflection) for a in truth
        )
        tau = ex.torques(sim.t, joints, sim.t)
        u = {}
        for (name, loop), a, tau_j in zip(loops.items(), truth, tau, strict=True):
            meas = ActuatorMeasurement(sim.t, a.joint_angle, a.spring_deflection,
                                       a.rotor_velocity, a.rotor_angle, a.motor_current,
                                       a.bus_voltage)  # fmt: skip
            cmd = loop.step(sim.t, tau_j, meas)
            u[name] = 0.0 if cmd.mode == MODE_DISABLED else cmd.v_md
        sim.step(u)
        angles.append([a.joint_angle for a in truth])
        speeds.append([a.joint_velocity for a in truth])
        deflections.append([a.spring_deflection for a in truth])
    angles_a, speeds_a, defl = np.array(angles), np.array(speeds), np.array(deflections)
    for k in range(2):
        # the guard acts on the command: momentum and the loop's lag carry a joint past its
        # cut (measured: 0.09 rad past the range end, 3.9 rad/s over the speed limit)
        lo, hi = settings.joint_min[k] - 0.15, settings.joint_max[k] + 0.15
        assert lo <= angles_a[:, k].min() and angles_a[:, k].max() <= hi, (k, angles_a[:, k])
        assert np.abs(speeds_a[:, k]).max() < settings.max_velocity + 5.0
        assert np.ptp(defl[:, k]) > 0.45, (k, np.ptp(defl[:, k]))  # measured 0.51, 0.48
        assert np.ptp(angles_a[:, k]) > 0.2  # the joint moved
    assert sim.foot_position()[1] > 0.0 and not sim.fallen
