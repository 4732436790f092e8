"""Energy bookkeeping: passive drop with HypoSEA springs, regeneration into the bus (4.6.4)."""

import numpy as np
import pytest

from jimi_description.hyposea import spring_energy
from jimi_description.params import load_robot
from jimi_sim.physics import EventKind, SimConfig, SimState, Simulator, SupplyConfig


@pytest.fixture(scope='module')
def robot():
    return load_robot('design')


def test_passive_drop_energy_only_decreases_by_the_dissipated_amount(robot):
    """Zero motor voltage (shorted windings): links + springs + inductors + rotors lose energy
    only through resistance, frictions and the impacts, and exactly that much."""
    sim = Simulator(robot, SimConfig(actuators='hyposea'))
    sim.reset('drop')
    e0 = sim.energies()
    totals = [e0.total]
    for _ in range(1200):
        sim.step({'hip': 0.0, 'knee': 0.0})
        totals.append(sim.energies().total)
    e1 = sim.energies()
    assert any(ev.kind == EventKind.TOUCHDOWN for ev in sim.events)
    assert e1.work_in == pytest.approx(0.0, abs=1e-12)  # no input at zero voltage
    assert np.max(np.diff(totals)) <= 1e-9, 'stored energy rose in some step'
    lost = e0.total - e1.total
    removed = e1.dissipated + e1.impact_loss - e1.contact_work
    assert lost > 5.0  # a real drop: joules, not rounding
    assert lost == pytest.approx(removed, rel=1e-7, abs=1e-6)
    assert e1.impact_loss > 0.0
    assert abs(e1.contact_work) < 1e-5  # a sticking foot does (almost) no work
    spring_now = sum(
        float(spring_energy(sim.actuator_truth(n).spring_deflection, robot.actuators[n]))
        for n in ('hip', 'knee')
    )
    assert e1.spring == pytest.approx(spring_now, abs=1e-12)
    assert e1.spring > 0.0  # the springs carry the weight


def test_soft_ground_drop_balances_the_work_of_the_ground(robot):
    """Soft ground (3.30-3.31) is stiff for RK4 (foot mass / K_GD ~ 0.3 ms): sub-step it."""
    sim = Simulator(robot, SimConfig(actuators='hyposea', contact='soft', substeps=4))
    sim.reset('drop')
    e0 = sim.energies()
    for _ in range(1200):
        sim.step({'hip': 0.0, 'knee': 0.0})
    e1 = sim.energies()
    lost = e0.total - e1.total
    assert e1.impact_loss == 0.0 and e1.contact_work < -5.0  # the ground absorbed the landing
    assert lost == pytest.approx(e1.dissipated - e1.contact_work, rel=1e-6)
    assert sim.in_contact and sim.grf[1] > 0.0


def _backdriven(robot, regeneration):
    """The knee rotor spun up fast against a small duty: back-EMF above the applied voltage."""
    config = SimConfig(
        actuators='hyposea',
        hyposea_input='duty',
        joint_friction=False,
        supply=SupplyConfig(regeneration=regeneration, capacitance=2e-4),
    )
    sim = Simulator(robot, config)
    base = sim.robot.actuators['knee']
    sim.reset('drop')
    state = sim.state()
    acts = dict(state.actuators)
    _, th_r, _ = acts['knee']
    acts['knee'] = (0.0, th_r, 150.0)  # [rad/s]: back-EMF 45 V
    sim.reset(SimState(state.q, state.v, 'flight', acts))
    assert base.K_T * 150.0 > 0.5 * base.supply_voltage
    return sim


def test_regeneration_into_a_bus_that_cannot_sink_current_raises_its_voltage(robot):
    stiff = _backdriven(robot, regeneration=True)
    floating = _backdriven(robot, regeneration=False)
    v_nominal = robot.actuators['knee'].supply_voltage
    peak = v_nominal
    for _ in range(30):
        stiff.step({'hip': 0.0, 'knee': 0.5})
        floating.step({'hip': 0.0, 'knee': 0.5})
        peak = max(peak, floating.bus_voltage)
    assert stiff.bus_voltage == pytest.approx(v_nominal)
    assert stiff.energies().work_in < 0.0  # energy went back into the battery
    assert peak > robot.actuators['knee'].max_voltage  # dangerous (4.6.4) ...
    assert any(e.kind == EventKind.BUS_OVERVOLTAGE for e in floating.events)  # ... and reported
