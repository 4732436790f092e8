"""Joint excitation in the harness: the multisine's bounds and spectrum, and every guard (the
closed loop on the hung simulated HypoSEAs: jimi_sim/test/test_sim_harness.py)."""

import math

import numpy as np
import pytest

from jimi_control.errors import ControlError
from jimi_control.excitation import Excitation, ExcitationSettings, JointSample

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
