"""Joint excitation in the harness: the multisine's bounds and spectrum, every guard, and a
closed loop on the simulated HypoSEAs hung in the harness (the torque loops in between) that
stays in its limits while it deflects the springs as identification needs."""

import math

import numpy as np
import pytest

from jimi_control.errors import ControlError
from jimi_control.excitation import Excitation, ExcitationSettings, JointSample
from jimi_control.hyposea_torque import MODE_DISABLED, ActuatorMeasurement, HypoSeaTorqueController
from jimi_description.params import load_robot

FREE = JointSample(0.5, 0.0, 0.0)


def test_the_multisine_stays_within_its_amplitude_and_puts_power_on_its_own_tones():
    s = ExcitationSettings(duration=30.0, amplitude=(7.0, 4.0), fade=1.0)
    ex = Excitation(s)
    t = np.arange(0.0, 30.0, 1e-3)
    tau = np.array([ex.signal(float(x)) for x in t])
    assert np.max(np.abs(tau[:, 0])) <= 7.0 + 1e-9 and np.max(np.abs(tau[:, 1])) <= 4.0 + 1e-9
    assert np.max(np.abs(tau[:, 0])) > 0.95 * 7.0  # it reaches its amplitude
    assert tau[0].tolist() == [0.0, 0.0] and ex.signal(31.0) == (0.0, 0.0)  # faded, then off
    window = tau[5000:25000]  # one 20 s period of the plateau: the tones fall on FFT bins
    freqs = np.fft.rfftfreq(window.shape[0], 1e-3)
    for j, (own, other) in enumerate([(0, 1), (1, 0)]):
        spectrum = np.abs(np.fft.rfft(window[:, j]))
        at = lambda f, sp=spectrum: sp[int(np.argmin(np.abs(freqs - f)))]  # noqa: E731
        assert min(at(f) for f in ex.frequencies[own]) > 1e3 * max(
            at(f) for f in ex.frequencies[other]
        ), j
        assert all(s.f_min - 1e-9 <= f <= s.f_max + 1e-9 for f in ex.frequencies[own])


def test_each_guard_cuts_only_the_torque_that_makes_things_worse():
    s = ExcitationSettings(joint_min=(-1.0, 0.0), joint_max=(1.0, 2.0), joint_margin=0.1)
    ex = Excitation(s)
    t = 3.0  # on the plateau, both torques non-zero
    ex.torques(0.0, (FREE, FREE), 0.0)  # starts the clock
    hip, knee = ex.signal(t)
    assert hip != 0.0 and knee != 0.0
    side = 1.0 if hip > 0 else -1.0
    out = JointSample(0.95 * side, 0.0, 0.0)  # 0.05 rad beyond the margin, pushed out
    assert ex.torques(t, (out, FREE), t) == (pytest.approx(-60.0 * 0.05 * side), knee)
    back = JointSample(-0.95 * side, 0.0, 0.0)  # beyond the other end, pushed back in
    assert ex.torques(t, (back, FREE), t) == (hip, knee)
    fast = JointSample(0.5, 10.0 * math.copysign(1.0, knee), 0.0)
    assert ex.torques(t, (FREE, fast), t) == (hip, 0.0)
    bent = JointSample(0.5, 0.0, 1.6)
    assert ex.torques(t, (bent, FREE), t) == (0.0, knee)
    assert ex.torques(t, (FREE, FREE), t - 0.2) == (0.0, 0.0)  # stale state
    assert set(ex.cuts) == {
        'hip: joint range', 'knee: velocity', 'hip: deflection', 'no joint state'
    }  # fmt: skip
    ex.estop()
    assert ex.torques(t, (FREE, FREE), t) == (0.0, 0.0) and ex.finished(t)


def test_bad_settings_are_refused_with_the_range():
    with pytest.raises(ControlError, match=r'amplitude\[knee\] = 500'):
        ExcitationSettings(amplitude=(1.0, 500.0))
    with pytest.raises(ControlError, match='leaves nothing inside the margin'):
        ExcitationSettings(joint_min=(0.0, 0.0), joint_max=(0.1, 1.0), joint_margin=0.1)


def test_the_hung_robot_is_excited_within_its_limits_through_the_torque_loops():
    """jimi_sim's HypoSEAs in the harness, the torque loops at 1 kHz, the guard on the exact
    joint state: the joints stay in range (plus what their momentum carries past a cut) and
    below the speed limit (plus the same), and the springs deflect over about the 0.5 rad
    the identification asks for."""
    from jimi_sim.physics import SimConfig, Simulator
    from jimi_sim.physics.config import HarnessConfig

    robot = load_robot('as_built')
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
