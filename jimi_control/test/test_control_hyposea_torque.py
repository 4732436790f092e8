"""The HypoSEA torque loop (4.25-4.29) against equations and a simulated actuator."""

import itertools
import math

import numpy as np
import pytest

from jimi_control.errors import ControlParameterError
from jimi_control.hyposea_torque import (
    MODE_DISABLED,
    MODE_DUTY,
    MODE_JOINT_TORQUE,
    MODE_VOLTAGE,
    ActuatorMeasurement,
    HypoSeaTorqueController,
    TorqueGains,
)
from jimi_description.hyposea import rotor_angle, spring_torque
from jimi_description.params import load_robot


@pytest.fixture(scope='module')
def p():
    return load_robot('design').actuators['knee']


def _meas(t, th_j=0.0, th_e=0.0, w_r=0.0, i=0.0, vb=42.0, p=None):
    th_r = float(rotor_angle(th_j, th_e, p)) if p is not None else 0.0
    return ActuatorMeasurement(t, th_j, th_e, w_r, th_r, i, vb)


def _simulate(p, tau_d, gains, duration=0.8, joint=lambda t: 0.0, handled=lambda k, t: t):
    """Locked (or driven) joint; motor RL circuit, rotor inertia, spring (4.4), 1 kHz loop.

    `tau_d` [N m], or the desired torque of the n-th sample, `tau_d(n)`; `handled(n, t)`: when
    the loop runs the n-th sample, taken at t [s] (the host's lag).
    """
    desired = tau_d if callable(tau_d) else lambda n: tau_d
    ctrl = HypoSeaTorqueController(p, gains)
    dt, i, th_r, w_r, v = 1e-5, 0.0, 0.0, 0.0, 0.0
    taus, cmds = [], []
    for k in range(int(duration / dt)):
        t = k * dt
        th_j = joint(t)
        th_e = th_r / p.G_er - p.G_je * th_j
        if k % 100 == 0:
            meas = ActuatorMeasurement(t, th_j, th_e, w_r, th_r, i, 42.0)
            cmd = ctrl.step(handled(k // 100, t), desired(k // 100), meas)
            v = cmd.v_md
            cmds.append(cmd)
        tau_e = float(spring_torque(th_e, p))
        i += (v - p.R_m * i - p.K_T * w_r) / p.L_m * dt
        w_r += (p.K_T * i - p.b_r * w_r - tau_e / p.G_er) / p.I_r * dt
        th_r += w_r * dt
        taus.append(tau_e * p.G_je)
    return taus, cmds


@pytest.mark.parametrize('tau_d', [-50.0, 10.0, 40.0, 70.0])
def test_closed_loop_reaches_the_desired_joint_torque(p, tau_d):
    taus, cmds = _simulate(p, tau_d, TorqueGains())
    assert taus[-1] == pytest.approx(tau_d, abs=0.02 * abs(tau_d) + 0.2)
    assert all(abs(c.v_md) <= 0.95 * 42.0 + 1e-9 for c in cmds)
    assert all(abs(c.i_md) <= p.max_current + 1e-9 for c in cmds)


def test_a_host_that_handles_samples_late_and_irregularly_commands_the_same(p):
    """Derivatives run on the sample stamps: the lag of the host does not enter the output.

    (On wall time, two samples handled 50 us apart made L_m di/dt twenty times too large and
    the voltage banged between its limits.)
    """
    rng = np.random.default_rng(3)
    lags = rng.uniform(0.0, 0.009, 1000)  # [s] within the 20 ms timeout
    lags[1::7] = lags[::7][: len(lags[1::7])] + 0.00095  # bursts: caught up 50 us after
    on_time = _simulate(p, 40.0, TorqueGains(), duration=0.3)[1]
    late = _simulate(p, 40.0, TorqueGains(), duration=0.3, handled=lambda n, t: t + lags[n])[1]
    assert [c.v_md for c in late] == [c.v_md for c in on_time]
    steady = [c.v_md for c in late[150:]]
    assert max(steady) - min(steady) < 0.1  # [V] holds still, no chatter


def test_a_gap_in_the_samples_restarts_the_di_dt_feed_forward(p):
    ctrl = HypoSeaTorqueController(p, TorqueGains())
    ctrl.step(0.0, 0.0, _meas(0.0, p=p))
    ctrl.step(0.001, 0.0, _meas(0.001, p=p))
    after_gap = ctrl.step(0.05, 30.0, _meas(0.05, p=p))  # 49 ms without samples
    fresh = HypoSeaTorqueController(p, TorqueGains()).step(0.05, 30.0, _meas(0.05, p=p))
    assert after_gap.v_md == pytest.approx(fresh.v_md, rel=1e-12)  # no L_m di/dt across it


def test_beyond_the_stall_torque_the_voltage_limit_holds_it_there(p):
    # Holding torque needs i = tau_j / (G_je G_er K_T) at R_m i <= 0.95 v_bus: 77 N m at 42 V.
    stall = 0.95 * 42.0 / p.R_m * p.K_T * p.G_er * p.G_je
    taus, cmds = _simulate(p, 90.0, TorqueGains())
    assert taus[-1] == pytest.approx(stall, rel=0.01)
    assert cmds[-1].limited


def test_equations_4_25_to_4_29(p):
    g = TorqueGains(K_P=2.0, K_D=0.0)
    ctrl = HypoSeaTorqueController(p, g)
    m = ActuatorMeasurement(0.0, 0.3, 0.1, 50.0, float(rotor_angle(0.3, 0.1, p)), 2.0, 40.0)
    cmd = ctrl.step(0.0, 30.0, m)
    assert float(spring_torque(cmd.theta_ed, p)) * p.G_je == pytest.approx(30.0, abs=0.02)
    assert cmd.theta_rd == pytest.approx(p.G_er * (p.G_je * 0.3 + cmd.theta_ed))  # (4.25)
    tau_md = 2.0 * (cmd.theta_ed - 0.1) + 30.0 / (p.G_je * p.G_er)  # (4.26)
    assert cmd.tau_md == pytest.approx(tau_md)
    assert cmd.i_md == pytest.approx(tau_md / p.K_T)  # (4.27)
    assert cmd.v_md == pytest.approx(p.R_m * cmd.i_md + p.K_T * 50.0)  # (4.28), first step
    assert cmd.duty == pytest.approx(cmd.v_md / 40.0)  # (4.29)
    assert cmd.mode == MODE_VOLTAGE and cmd.setpoint == cmd.v_md


def test_duty_output_and_limits(p):
    ctrl = HypoSeaTorqueController(p, TorqueGains(output='duty', max_duty=0.5))
    cmd = ctrl.step(0.0, 100.0, _meas(0.0, p=p))  # far from the target: saturates
    assert cmd.mode == MODE_DUTY and cmd.limited
    assert abs(cmd.setpoint) <= 0.5 + 1e-12
    assert abs(cmd.i_md) <= p.max_current
    assert ctrl.limited == 1


def test_bad_inputs_disable_the_output_and_are_counted(p):
    ctrl = HypoSeaTorqueController(p)
    assert ctrl.step(0.0, math.nan, _meas(0.0, p=p)).mode == MODE_DISABLED
    assert ctrl.step(0.0, 5.0, _meas(0.0, vb=0.2, p=p)).reason.startswith('bus voltage')
    assert ctrl.rejected == 2
    stale = ctrl.step(1.0, 5.0, _meas(0.0, p=p))
    assert stale.mode == MODE_DISABLED and 'old' in stale.reason
    old_cmd = ctrl.step(1.0, 5.0, _meas(1.0, p=p), tau_stamp=0.5)
    assert old_cmd.mode == MODE_DISABLED and 'command' in old_cmd.reason


def test_gain_validation_names_the_gain():
    with pytest.raises(ControlParameterError, match='K_P = -1'):
        TorqueGains(K_P=-1.0)
    with pytest.raises(ControlParameterError, match='output'):
        TorqueGains(output='current')


def test_joint_torque_pass_through_clips_to_what_the_spring_can_hold(p):
    ctrl = HypoSeaTorqueController(p, TorqueGains(output='joint_torque'))
    cmd = ctrl.step(0.0, 42.0, _meas(0.0, p=p))
    assert cmd.mode == MODE_JOINT_TORQUE and cmd.setpoint == 42.0
    big = ctrl.step(0.001, 1e4, _meas(0.001, p=p))
    assert big.limited and big.setpoint == pytest.approx(ctrl.torque_range[1])


def _staircase(n: int) -> float:
    """A stance-like torque ramp (0 -> 40 N m in 0.1 s) the controller steps every 4 samples."""
    held = (n // 4) * 4e-3  # [s]
    return 40.0 * min(held / 0.1, 1.0)


def test_a_stepped_setpoint_is_damped_on_the_measurement_without_banging_the_voltage(p):
    """derivative "measurement" (an option; the default is 'error', 4.26): a torque the
    controller steps every few samples gives no derivative kick; differenced per sample each
    step is a spike of thetadot_ed that K_D turns into a voltage jump."""
    kicked = _simulate(p, _staircase, TorqueGains(derivative='error'), duration=0.4)
    damped = _simulate(p, _staircase, TorqueGains(derivative='measurement'), duration=0.4)

    def swing(cmds):  # total variation of the voltage, and its largest sample-to-sample jump
        steps = [abs(b.v_md - a.v_md) for a, b in itertools.pairwise(cmds)]
        return sum(steps), max(steps)

    (tv_kicked, jump_kicked), (tv_damped, jump_damped) = swing(kicked[1]), swing(damped[1])
    assert damped[0][-1] == pytest.approx(40.0, abs=1.0)  # it still reaches the torque
    assert tv_damped < 0.5 * tv_kicked and jump_damped < 0.3 * jump_kicked
    with pytest.raises(ControlParameterError, match="derivative = 'setpoint'"):
        TorqueGains(derivative='setpoint')


def test_states_handled_too_rarely_turn_the_output_off_until_they_come_at_rate_again(p):
    """A voltage loop on a third of a 1 kHz plant's samples (an overloaded host) is a limit
    cycle at the voltage limits; it goes safe instead, says why, and comes back by itself."""
    ctrl = HypoSeaTorqueController(p, TorqueGains())  # min_rate 500 Hz
    t, modes = 0.0, []

    def run(n, period):
        nonlocal t
        out = []
        for _ in range(n):
            t += period
            out.append(ctrl.step(t, 10.0, _meas(t, p=p)))
        return out

    at_rate = run(200, 1e-3)
    assert all(c.mode == MODE_VOLTAGE for c in at_rate)
    slow = run(60, 3e-3)  # 333 Hz for 0.18 s
    modes = [c.mode for c in slow]
    first_off = modes.index(MODE_DISABLED)
    assert first_off < 15  # within ~2 averaging time constants
    assert all(m == MODE_DISABLED for m in modes[first_off:])
    assert 'handled at 3' in slow[-1].reason and '< min_rate 500 Hz' in slow[-1].reason
    assert ctrl.too_slow == len(modes) - first_off
    back = run(100, 1e-3)
    assert back[0].mode == MODE_DISABLED and back[-1].mode == MODE_VOLTAGE  # hysteresis, then on
    off = HypoSeaTorqueController(p, TorqueGains(min_rate=0.0))
    assert all(
        off.step(k * 3e-3, 10.0, _meas(k * 3e-3, p=p)).mode == MODE_VOLTAGE for k in range(60)
    )


def test_a_lossy_stream_above_min_rate_keeps_the_loop_on(p):
    """20 % of a 1 kHz stream lost is 800 Hz, above min_rate 500 Hz: never off. Half of it
    lost (500 Hz, at the limit) is mostly off; and a pass-through (the board's own torque
    loop) is never switched off for its setpoints' rate."""
    rng = np.random.default_rng(7)

    def modes(loss, gains):
        ctrl = HypoSeaTorqueController(p, gains)
        kept = [k * 1e-3 for k in range(1, 20001) if rng.random() >= loss]
        return [ctrl.step(t, 10.0, _meas(t, p=p)).mode for t in kept]

    lossy = modes(0.2, TorqueGains())
    assert lossy.count(MODE_DISABLED) == 0, lossy.count(MODE_DISABLED)
    half = modes(0.5, TorqueGains())
    assert half.count(MODE_DISABLED) > 0.3 * len(half)
    through = modes(0.7, TorqueGains(output='joint_torque'))  # 300 Hz of setpoints
    assert set(through) == {MODE_JOINT_TORQUE}
