"""Emulated board semantics: the driver's gate (timeout, limits, e-stop) and the loops."""

import math

import numpy as np
import pytest

from jimi_description.params import load_robot
from jimi_hardware.protocol import Mode
from jimi_hardware.safety import CommandRequest
from jimi_sim.physics import SimConfig, SimState
from jimi_sim.runner import SimRunner

TIMEOUT = 32  # jimi_msgs/ActuatorState FAULT_COMMAND_TIMEOUT
LIMIT = 1024  # FAULT_LIMIT
ESTOP = 128  # FAULT_ESTOP


@pytest.fixture(scope='module')
def robot():
    return load_robot('design')


def _runner(robot, actuators='hyposea', **kw):
    return SimRunner(robot, SimConfig(actuators=actuators), 'standing', **kw)


def test_a_stale_command_gives_zero_duty_and_a_timeout_fault(robot):
    r = _runner(robot, command_timeout=0.02)
    r.command('knee', CommandRequest(mode=1, setpoint=0.2, received=r.sim.t))
    out = r.step()
    assert out.board['knee'].duty == pytest.approx(0.2) and out.board['knee'].faults == 0
    for _ in range(25):
        out = r.step()
    assert out.board['knee'].duty == 0.0
    assert out.board['knee'].faults & TIMEOUT and out.board['knee'].mode == Mode.DISABLED
    assert out.board['hip'].faults & TIMEOUT  # never commanded


def test_over_limit_setpoints_are_refused_and_bad_commands_counted(robot):
    r = _runner(robot)
    r.command('hip', CommandRequest(mode=2, setpoint=60.0, received=0.0))  # > 48 V
    out = r.step()
    assert out.board['hip'].duty == 0.0 and out.board['hip'].faults & LIMIT
    assert not r.command('hip', CommandRequest(mode=2, setpoint=float('nan'), received=0.0))
    assert not r.command('ankle', CommandRequest(mode=1, setpoint=0.1, received=0.0))
    assert not r.command('hip', CommandRequest(mode=9, setpoint=0.1, received=0.0))
    assert r.counters.rejected_commands == 3 and 'unknown mode 9' in r.counters.last_rejection


def test_estop_forces_the_safe_output(robot):
    r = _runner(robot)
    r.set_estop(True)
    r.command('knee', CommandRequest(mode=1, setpoint=0.5, received=0.0))
    out = r.step()
    assert out.board['knee'].duty == 0.0 and out.board['knee'].faults & ESTOP


def test_voltage_mode_applies_v_over_bus(robot):
    r = _runner(robot)
    r.command('knee', CommandRequest(mode=2, setpoint=21.0, received=0.0))
    out = r.step()
    assert out.board['knee'].duty == pytest.approx(21.0 / robot.actuators['knee'].supply_voltage)
    assert r.sim.actuator_truth('knee').applied_voltage == pytest.approx(21.0)


@pytest.mark.parametrize('actuators', ['hyposea', 'ideal'])
def test_joint_torque_mode_tracks_the_commanded_torque(robot, actuators):
    """High in the air, a 2 Hz torque swings the leg: the spring torque follows (4.25-4.29)."""
    r = _runner(robot, actuators=actuators)
    state = r.sim.state()
    r.sim.reset(SimState((state.q[0], 30.0, *state.q[2:]), contact='flight'))
    errors = []
    for k in range(600):
        wanted = 3.0 * math.sin(2 * math.pi * 2.0 * k * 1e-3)
        r.command('knee', CommandRequest(mode=4, setpoint=wanted, received=r.sim.t))
        r.command('hip', CommandRequest(mode=4, setpoint=-wanted, received=r.sim.t))
        r.step()
        knee = r.sim.actuator_truth('knee')
        if actuators == 'hyposea':
            errors.append(knee.spring_torque - 3.0 * math.sin(2 * math.pi * 2.0 * (k + 1) * 1e-3))
        else:  # the torque held over the step, plus the joint friction b_j w (3.29)
            b_j = robot.actuators['knee'].b_j
            errors.append(knee.joint_torque + b_j * knee.joint_velocity - wanted)
    rms = float(np.sqrt(np.mean(np.square(errors[100:]))))
    if actuators == 'hyposea':
        assert rms < 0.6  # [N m] of a 3 N m amplitude, through the spring and the rotor loop
    else:
        assert rms < 1e-9


def test_current_mode_tracks_the_current_until_the_back_emf_saturates_the_duty(robot):
    r = _runner(robot)
    currents, duties = [], []
    for _ in range(40):
        r.command('knee', CommandRequest(mode=3, setpoint=4.0, received=r.sim.t))
        duties.append(r.step().board['knee'].duty)
        currents.append(r.sim.actuator_truth('knee').motor_current)
    assert all(abs(i - 4.0) < 0.5 for i in currents[:6])  # the board current loop holds 4 A
    # ... while the rotor speeds up; once K_T w nears the bus voltage the duty saturates at 1
    # and the current falls (the voltage limit of a real board, not a simulator artefact).
    assert max(duties) == pytest.approx(1.0) and min(currents[15:]) < 3.0


@pytest.mark.parametrize(('substeps', 'tolerance'), [(1, 3e-3), (4, 2e-5)])
def test_a_knee_torque_pulse_makes_the_robot_hop_and_the_battery_pays_for_it(
    robot, substeps, tolerance
):
    """Full chain: torque loop -> motor voltage -> RL motor -> rotor -> spring -> leg -> ground.
    The robot leaves the ground, flies ballistically and lands; the electrical work drawn
    equals the mechanical + stored energy gained plus everything dissipated. At 1 ms the
    RL circuit (L/R = 1.04 ms) at full voltage costs RK4 ~0.2 % of the books; 4 sub-steps
    cut that ~250x (4th order)."""
    r = SimRunner(robot, SimConfig(actuators='hyposea', substeps=substeps), 'standing')
    e0 = r.sim.energies()
    peak_grf = 0.0
    flight_pcz = []
    for k in range(600):
        torque = -30.0 if k < 250 else 0.0  # [N m]: extend the knee for 0.25 s
        r.command('knee', CommandRequest(mode=4, setpoint=torque, received=r.sim.t))
        r.command('hip', CommandRequest(mode=4, setpoint=0.0, received=r.sim.t))
        r.step()
        peak_grf = max(peak_grf, r.sim.grf[1])
        if not r.sim.in_contact:
            flight_pcz.append((r.sim.t, r.sim.robot_state().p_cz))
    kinds = [e.kind.name for e in r.sim.events]
    assert 'LIFTOFF' in kinds and 'TOUCHDOWN' in kinds[kinds.index('LIFTOFF') :]
    assert peak_grf > robot.total_mass * robot.plane_gravity  # it pushed off
    (t0, p0), (t1, p1) = flight_pcz[1], flight_pcz[-2]
    weight = robot.total_mass * robot.plane_gravity
    assert (p1 - p0) / (t1 - t0) == pytest.approx(-weight, rel=1e-6)
    e1 = r.sim.energies()
    assert e1.work_in > 5.0  # joules from the battery
    gained = e1.total - e0.total
    spent = e1.dissipated + e1.impact_loss - e1.contact_work
    assert e1.work_in == pytest.approx(gained + spent, rel=tolerance)
