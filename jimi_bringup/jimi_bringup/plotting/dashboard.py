"""The data behind the dashboard: the thesis' Fig 3.8 (section 3.6) from a bag (pure, no rclpy).

Four columns of four panels, as in the thesis:

1. joint and CoM motion: joint angles (theta_k, theta_h, theta_b, foot x/z), joint and foot
   velocities, joint torques and GRFs, CoM momenta (p_cx, p_cz, L_c);
2. rotor motion: rotor angles, rotor velocities, controller phase sigma, CoM torque dL_c/dt;
3. energy and power: HypoSEA deflections, energies T, V, V_ke, V_he, E, joint and viscous
   powers, rotor and spring powers;
4. torque relationships: position-torque loops, velocity-torque and acceleration-torque with
   the motor feasibility diamonds, deflection-torque with the spring curve (4.4).

Sources are the topics of the graph contract (CONTRIBUTING.md). The robot state comes from
``simulator/ground_truth/robot_state`` when the bag has it (the truth), else ``robot_state``
(the estimate; when both are there the estimated joint angles are drawn beside the truth).
A panel whose source is absent has no data traces and names the topic in ``missing``; the
renderer draws it empty with 'no data: <topic>'. Derived quantities: ``physics``.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
import math
from pathlib import Path
from typing import Any, Literal

import numpy as np

from jimi_bringup.plotting.bagread import Table, TimeSource, common_start_ns, open_bag
from jimi_bringup.plotting.physics import (
    ActuatorPowers,
    FloatArray,
    acceleration_diamond,
    actuator_powers,
    derivative,
    link_energies,
    spring_energies,
    velocity_diamond,
)
from jimi_bringup.plotting.series import Extractor, Series, field_extractor
from jimi_description.hyposea import spring_torque
from jimi_description.model import build_model
from jimi_description.params import ACTUATOR_NAMES, HypoSeaParams, RobotParams, load_robot

ACTUATORS = ('knee', 'hip')  # thesis order of the legends: knee first
SHORT = {'knee': 'k', 'hip': 'h'}
TOPIC_TRUTH = 'simulator/ground_truth/robot_state'
TOPIC_STATE = 'robot_state'
TOPIC_SIM_ENERGY = 'simulator/ground_truth/energy'
TOPIC_SIM_EVENTS = 'simulator/ground_truth/contact_events'
TOPIC_COMMAND = 'joint_torque_command'
TOPIC_STATUS = 'controller/status'
COLUMNS = 4
ROWS = 4
TIME_LABEL = 't [s]'

_ROBOT_FIELDS = (
    'theta_shank', 'theta_thigh', 'theta_body', 'foot_x', 'foot_z',
    'theta_shank_rate', 'theta_thigh_rate', 'theta_body_rate', 'foot_x_rate', 'foot_z_rate',
    'knee_angle', 'hip_angle', 'knee_rate', 'hip_rate',
    'p_cx', 'p_cz', 'l_c', 'grf_x', 'grf_z',
)  # fmt: skip
_ACTUATOR_FIELDS = ('rotor_angle', 'rotor_velocity', 'spring_deflection', 'joint_angle')
_ACTUATOR_FIELDS_ALL = (*_ACTUATOR_FIELDS, 'spring_torque', 'bus_voltage')
_STATUS_FIELDS = ('sigma', 'phase', 'knee_torque', 'hip_torque')
_SIM_ENERGY_FIELDS = (
    'kinetic', 'potential', 'spring', 'total', 'balance', 'power_joint_hip', 'power_joint_knee',
)  # fmt: skip
_ESTIMATE_FIELDS = ('joint_torque', 'power_external', 'power_spring')
_OPTIONAL_FIELDS = (
    TOPIC_SIM_ENERGY, TOPIC_SIM_EVENTS, 'actuators/knee/estimate', 'actuators/hip/estimate',
)  # fmt: skip
"""Topics of the simulator whose fields are read only where the bag's type has them."""
TOUCHDOWN, LIFTOFF = 1, 2  # jimi_msgs/ContactEvent kinds
EVENT_NAMES = {
    1: 'touchdown', 2: 'liftoff', 3: 'friction_violation', 4: 'slip_start', 5: 'slip_stop',
    6: 'wall_collision', 7: 'push', 8: 'bus_overvoltage',
}  # fmt: skip
"""jimi_msgs/ContactEvent kind -> name of its count in the summary stats (``sim.events.*``)."""


def state_topic(name: str) -> str:
    """``actuators/<name>/state``."""
    return f'actuators/{name}/state'


def estimate_topic(name: str) -> str:
    """``actuators/<name>/estimate``."""
    return f'actuators/{name}/estimate'


TraceStyle = Literal['line', 'points', 'outline']


@dataclass
class Trace:
    """One curve of a panel: y over x, drawn as a line, as points, or as a model outline."""

    label: str
    x: FloatArray
    y: FloatArray
    style: TraceStyle = 'line'
    offset: float = 0.0  # added to y when drawn only (the thesis shifts V and E by -60 J) [J]

    @property
    def display_label(self) -> str:
        """The legend entry, naming a display offset."""
        if self.offset == 0.0:
            return self.label
        return f'{self.label} {"+" if self.offset > 0 else "-"} {abs(self.offset):g} J'


@dataclass
class Panel:
    """One axes of the dashboard and the data behind it."""

    key: str
    column: int  # 0..3, the thesis' columns
    row: int  # 0..3, top to bottom
    title: str
    xlabel: str
    ylabel: str
    traces: list[Trace] = field(default_factory=list)
    missing: list[str] = field(default_factory=list)  # source topics absent from the bag

    @property
    def empty(self) -> bool:
        """No measured data (a model outline alone does not count)."""
        return not any(t.style != 'outline' and t.x.size for t in self.traces)

    def trace(self, label: str) -> Trace:
        """The trace with that label (KeyError names the labels there are)."""
        for t in self.traces:
            if t.label == label:
                return t
        raise KeyError(f'panel {self.key!r} has no trace {label!r}: {self.labels()}')

    def labels(self) -> list[str]:
        """Labels of the traces, in drawing order."""
        return [t.label for t in self.traces]


@dataclass
class Dashboard:
    """Every panel plus what was read and what was missing."""

    bag: str
    robot: str
    panels: list[Panel]
    sources: dict[str, str]  # role ('robot_state', 'knee', ...) -> topic used
    missing: list[str]  # absent topics, sorted
    messages: dict[str, int]  # messages read per topic
    undecodable: dict[str, int]  # messages that could not be deserialized, per topic
    decimated: dict[str, int]  # messages skipped on purpose (``max_rate``), per topic
    time_source: dict[str, str]  # per topic: 'header' or 'log'
    stats: dict[str, float]  # diamond fractions, energy figures (see ``summary``)

    def panel(self, key: str) -> Panel:
        """The panel with that key."""
        for p in self.panels:
            if p.key == key:
                return p
        raise KeyError(f'no panel {key!r}: {[p.key for p in self.panels]}')

    def time_series(self) -> list[Series]:
        """Every data trace of the time panels as a series ``<panel>/<label>``, for CSV export.

        Values as computed (no display offsets); the x-y panels of column 4 are left out.
        """
        return [
            Series(f'{p.key}/{t.label}', t.x, t.y)
            for p in self.panels
            if p.xlabel == TIME_LABEL
            for t in p.traces
            if t.style == 'line'
        ]

    def summary(self) -> dict[str, Any]:
        """A JSON-able summary: panels (empty ones named with their missing topics), stats."""
        return {
            'bag': self.bag,
            'robot': self.robot,
            'panels': len(self.panels),
            'empty_panels': {p.key: p.missing for p in self.panels if p.empty},
            'missing_topics': self.missing,
            'sources': self.sources,
            'messages': self.messages,
            'undecodable': self.undecodable,
            'decimated': self.decimated,
            'time_source': self.time_source,
            'stats': {k: (None if math.isnan(v) else v) for k, v in self.stats.items()},
        }


def _resample(t_src: FloatArray, y_src: FloatArray, t_dst: FloatArray) -> FloatArray:
    """y_src linearly interpolated at t_dst; NaN outside the source's time span."""
    out = np.full(t_dst.shape, np.nan)
    if t_src.size == 0:
        return out
    inside = (t_dst >= t_src[0]) & (t_dst <= t_src[-1])
    out[inside] = np.interp(t_dst[inside], t_src, y_src)
    return out


def torque_by_name(name: str) -> Extractor:
    """The ``torque`` entry named ``name`` of a JointTorqueCommand (NaN when not in it) [N m]."""

    def extract(msg: Any) -> float:
        names = list(msg.name)
        if name not in names or names.index(name) >= len(msg.torque):
            return float('nan')
        return float(msg.torque[names.index(name)])

    return extract


def _requests(ns: str) -> dict[str, dict[str, Extractor]]:
    def cols(fields: tuple[str, ...]) -> dict[str, Extractor]:
        return {f: field_extractor(f) for f in fields}

    req: dict[str, dict[str, Extractor]] = {
        f'{ns}/{TOPIC_TRUTH}': cols(_ROBOT_FIELDS),
        f'{ns}/{TOPIC_STATE}': cols(_ROBOT_FIELDS),
        f'{ns}/{TOPIC_COMMAND}': {n: torque_by_name(n) for n in ACTUATORS},
        f'{ns}/{TOPIC_STATUS}': cols(_STATUS_FIELDS),
        f'{ns}/{TOPIC_SIM_ENERGY}': cols(_SIM_ENERGY_FIELDS),
        f'{ns}/{TOPIC_SIM_EVENTS}': cols(('kind',)),
    }
    for name in ACTUATORS:
        req[f'{ns}/{state_topic(name)}'] = cols(_ACTUATOR_FIELDS_ALL)
        req[f'{ns}/{estimate_topic(name)}'] = cols(_ESTIMATE_FIELDS)
    return req


class _Builder:
    """Builds the 16 panels from the tables read (one instance per dashboard)."""

    def __init__(
        self,
        tables: dict[str, Table],
        robot: RobotParams,
        ns: str,
        supply_voltage: float | None,
    ) -> None:
        self.robot = robot
        self.ns = ns
        self.tables = tables
        self.t0 = common_start_ns(tables)
        self.supply_voltage = supply_voltage
        self.stats: dict[str, float] = {}
        self.sources: dict[str, str] = {}
        self._tau: dict[str, FloatArray] = {}
        truth, est = self.get(TOPIC_TRUTH), self.get(TOPIC_STATE)
        self.state = truth if truth is not None else est
        self.state_estimate = est if truth is not None else None
        self.state_name = TOPIC_TRUTH if truth is not None else TOPIC_STATE
        if self.state is not None:
            self.sources['robot_state'] = self.state_name
        self.act: dict[str, Table | None] = {n: self.get(state_topic(n)) for n in ACTUATORS}
        for n in ACTUATORS:
            if self.act[n] is not None:
                self.sources[n] = state_topic(n)
        self.powers: dict[str, ActuatorPowers | None] = {n: self._powers(n) for n in ACTUATORS}

    def get(self, topic: str) -> Table | None:
        table = self.tables.get(f'{self.ns}/{topic}')
        return table if table is not None and len(table) else None

    def t(self, table: Table) -> FloatArray:
        return table.t(self.t0)

    def params(self, name: str) -> HypoSeaParams:
        if name not in self.robot.actuators:
            raise ValueError(
                f'robot {self.robot.name!r} describes no actuator {name!r} '
                f'(has {sorted(self.robot.actuators)}; expected {list(ACTUATOR_NAMES)})'
            )
        return self.robot.actuators[name]

    def spring_tau(self, name: str) -> FloatArray:
        """tau_e [N m]: the board's calibrated value, the model's (4.4) where it is NaN."""
        if name in self._tau:
            return self._tau[name]
        table = self.act[name]
        assert table is not None
        tau = table.columns['spring_torque'].copy()
        bad = ~np.isfinite(tau)
        self.stats[f'{name}.spring_torque_from_model'] = float(np.count_nonzero(bad))
        if np.any(bad):
            theta_e = table.columns['spring_deflection'][bad]
            tau[bad] = spring_torque(theta_e, self.params(name))
        self._tau[name] = tau
        return tau

    def _powers(self, name: str) -> ActuatorPowers | None:
        table = self.act[name]
        if table is None:
            return None
        c = table.columns
        bus = c['bus_voltage'][np.isfinite(c['bus_voltage'])]
        if bus.size:  # regeneration can raise the bus (4.6.4): report its peak [V]
            self.stats[f'{name}.bus_voltage_max_V'] = float(bus.max())
            limit = self.params(name).max_voltage
            self.stats[f'{name}.bus_over_limit_samples'] = float(np.count_nonzero(bus > limit))
        return actuator_powers(
            self.t(table),
            c['rotor_angle'],
            c['rotor_velocity'],
            c['spring_deflection'],
            self.spring_tau(name),
            self.params(name),
        )

    def commands(self) -> tuple[FloatArray, dict[str, FloatArray]] | None:
        """Commanded joint torques tau_jn [N m] over time [s], by joint name.

        From ``joint_torque_command``, else the torques ``controller/status`` reports
        (``knee_torque``, ``hip_torque``); None when the bag has neither.
        """
        cmd = self.get(TOPIC_COMMAND)
        if cmd is not None:
            self.sources['command'] = TOPIC_COMMAND
            return self.t(cmd), {n: cmd.columns[n] for n in ACTUATORS}
        status = self.get(TOPIC_STATUS)
        if status is not None:
            self.sources['command'] = TOPIC_STATUS
            return self.t(status), {n: status.columns[f'{n}_torque'] for n in ACTUATORS}
        return None

    def voltage(self, name: str) -> float:
        return (
            self.params(name).supply_voltage
            if self.supply_voltage is None
            else self.supply_voltage
        )

    # -- one method per column ------------------------------------------------------------
    def column_motion(self) -> list[Panel]:
        s = self.state
        angles = Panel('joint_angles', 0, 0, 'Joint angles', TIME_LABEL, 'rad, m')
        rates = Panel(
            'joint_velocities', 0, 1, 'Joint and foot velocities', TIME_LABEL, 'rad/s, m/s'
        )
        torques = Panel('joint_torques', 0, 2, 'Joint torques and GRF', TIME_LABEL, 'N m, N')
        momenta = Panel('com_momenta', 0, 3, 'CoM momenta', TIME_LABEL, 'kg m/s, kg m^2/s')
        if s is None:
            for p in (angles, rates, momenta):
                p.missing.append(TOPIC_STATE)
            torques.missing.append(TOPIC_STATE)
        else:
            t, c = self.t(s), s.columns
            for label, key in (
                ('theta_k', 'knee_angle'), ('theta_h', 'hip_angle'), ('theta_b', 'theta_body'),
                ('x_f', 'foot_x'), ('z_f', 'foot_z'),
            ):  # fmt: skip
                angles.traces.append(Trace(label, t, c[key]))
            if self.state_estimate is not None:
                te, ce = self.t(self.state_estimate), self.state_estimate.columns
                angles.traces.append(Trace('theta_k (est)', te, ce['knee_angle']))
                angles.traces.append(Trace('theta_h (est)', te, ce['hip_angle']))
            for label, key in (
                ('omega_k', 'knee_rate'), ('omega_h', 'hip_rate'),
                ('xdot_f', 'foot_x_rate'), ('zdot_f', 'foot_z_rate'),
            ):  # fmt: skip
                rates.traces.append(Trace(label, t, c[key]))
            torques.traces.append(Trace('F_fx', t, c['grf_x']))
            torques.traces.append(Trace('F_fz', t, c['grf_z']))
            for label, key in (('p_cx', 'p_cx'), ('p_cz', 'p_cz'), ('L_c', 'l_c')):
                momenta.traces.append(Trace(label, t, c[key]))
        for name in ACTUATORS:
            a = self.act[name]
            if a is None:
                torques.missing.append(state_topic(name))
            else:
                tau_j = self.params(name).G_je * self.spring_tau(name)
                torques.traces.append(Trace(f'tau_{SHORT[name]}', self.t(a), tau_j))
        cmd = self.commands()
        if cmd is None:
            torques.missing.append(TOPIC_COMMAND)
        else:
            for name in ACTUATORS:
                label = f'tau_{SHORT[name]}n (cmd)'
                torques.traces.append(Trace(label, cmd[0], cmd[1][name]))
        for name in ACTUATORS:
            est = self.get(estimate_topic(name))
            if est is None:
                torques.missing.append(estimate_topic(name))
            else:
                label = f'tau_{SHORT[name]} (est)'
                if 'joint_torque' in est.columns:
                    y = est.columns['joint_torque']
                    torques.traces.append(Trace(label, self.t(est), y))
        return [angles, rates, torques, momenta]

    def column_rotor(self) -> list[Panel]:
        angle = Panel('rotor_angles', 1, 0, 'Rotor angles', TIME_LABEL, 'rad')
        vel = Panel('rotor_velocities', 1, 1, 'Rotor velocities', TIME_LABEL, 'rad/s')
        sigma = Panel('sigma', 1, 2, 'Controller phase sigma', TIME_LABEL, '-')
        com = Panel('com_torque', 1, 3, 'CoM torque dL_c/dt', TIME_LABEL, 'N m')
        for name in ACTUATORS:
            a, pw = self.act[name], self.powers[name]
            if a is None or pw is None:
                angle.missing.append(state_topic(name))
                vel.missing.append(state_topic(name))
                continue
            k = SHORT[name]
            angle.traces.append(Trace(f'theta_{k}r', self.t(a), a.columns['rotor_angle']))
            vel.traces.append(Trace(f'omega_{k}r', self.t(a), pw.rotor_velocity))
        status = self.get(TOPIC_STATUS)
        if status is None:
            sigma.missing.append(TOPIC_STATUS)
        else:
            t = self.t(status)
            sigma.traces.append(Trace('sigma', t, status.columns['sigma']))
            sigma.traces.append(Trace('stance', t, status.columns['phase']))
        events = self.get(TOPIC_SIM_EVENTS)
        if events is not None and 'kind' in events.columns:
            t, kind = self.t(events), events.columns['kind']
            for label, code, level in (('touchdown', TOUCHDOWN, np.pi), ('liftoff', LIFTOFF, 0.0)):
                at = t[kind == code]
                sigma.traces.append(Trace(label, at, np.full(at.shape, level), 'points'))
            for code, name in EVENT_NAMES.items():
                self.stats[f'sim.events.{name}'] = float(np.count_nonzero(kind == code))
            known = np.isin(kind, list(EVENT_NAMES))
            self.stats['sim.events.other'] = float(np.count_nonzero(~known))
        if self.state is None:
            com.missing.append(TOPIC_STATE)
        else:
            t = self.t(self.state)
            com.traces.append(Trace('dL_c/dt', t, derivative(self.state.columns['l_c'], t)))
        return [angle, vel, sigma, com]

    def column_energy(self) -> list[Panel]:
        defl = Panel('deflections', 2, 0, 'HypoSEA deflections', TIME_LABEL, 'rad')
        energy = Panel('energies', 2, 1, 'Mechanical energy', TIME_LABEL, 'J')
        joint = Panel('joint_power', 2, 2, 'Joint power', TIME_LABEL, 'W')
        rotor = Panel('rotor_spring_power', 2, 3, 'Rotor and spring power', TIME_LABEL, 'W')
        springs: dict[str, tuple[FloatArray, FloatArray]] = {}
        for name in ACTUATORS:
            a, pw = self.act[name], self.powers[name]
            if a is None or pw is None:
                for p in (defl, energy, joint, rotor):
                    p.missing.append(state_topic(name))
                continue
            k, t = SHORT[name], self.t(a)
            theta_e = a.columns['spring_deflection']
            defl.traces.append(Trace(f'theta_{k}e', t, theta_e))
            springs[name] = (t, spring_energies(theta_e, self.params(name)))
            joint.traces.append(Trace(f'P_{k}', t, pw.joint))
            joint.traces.append(Trace(f'P_{k}v', t, pw.viscous))
            rotor.traces.append(Trace(f'P_{k}r', t, pw.rotor))
            rotor.traces.append(Trace(f'P_{k}e', t, pw.spring))
        for name in ACTUATORS:  # the HypoSEA observers' power flows (6.4), beside ours
            est = self.get(estimate_topic(name))
            if est is None:
                continue
            k, t = SHORT[name], self.t(est)
            if 'power_external' in est.columns:
                joint.traces.append(Trace(f'P_{k} (est)', t, est.columns['power_external']))
            if 'power_spring' in est.columns:
                rotor.traces.append(Trace(f'P_{k}e (est)', t, est.columns['power_spring']))
        self._sim_energy(energy, joint)
        if self.state is None:
            energy.missing.append(TOPIC_STATE)
            for name, (t, v_e) in springs.items():
                energy.traces.append(Trace(f'V_{SHORT[name]}e', t, v_e))
            return [defl, energy, joint, rotor]
        t, c = self.t(self.state), self.state.columns
        q = np.column_stack([c[f] for f in _ROBOT_FIELDS[:5]])
        qd = np.column_stack([c[f] for f in _ROBOT_FIELDS[5:10]])
        links = link_energies(build_model(self.robot), q, qd)
        finite = links.potential[np.isfinite(links.potential)]
        # The thesis shifts V and E down (by 60 J) to share the axis with T and the springs.
        shift = -10.0 * math.floor(float(np.min(finite)) / 10.0) if finite.size else 0.0
        energy.traces.append(Trace('T', t, links.kinetic))
        energy.traces.append(Trace('V', t, links.potential, offset=shift))
        for name, (ta, v_e) in springs.items():
            energy.traces.append(Trace(f'V_{SHORT[name]}e', t, _resample(ta, v_e, t)))
        if len(springs) == len(ACTUATORS):
            total = links.kinetic + links.potential
            for name in ACTUATORS:
                total = total + energy.trace(f'V_{SHORT[name]}e').y
            energy.traces.append(Trace('E', t, total, offset=shift))
            ok = total[np.isfinite(total)]
            self.stats['energy.E_min_J'] = float(ok.min()) if ok.size else math.nan
            self.stats['energy.E_max_J'] = float(ok.max()) if ok.size else math.nan
        self._compare_with_sim(energy)
        return [defl, energy, joint, rotor]

    def _compare_with_sim(self, energy: Panel) -> None:
        """Largest |ours - simulator's| of T + V and of V_ke + V_he, at the simulator's times.

        Ours come from the --robot description and the recorded states, the simulator's from
        its own model: a mismatch means a different robot description or a modelling bug.
        """
        sim = self.get(TOPIC_SIM_ENERGY)
        labels = energy.labels()
        if sim is None or not {'T', 'V'} <= set(labels):
            return
        t_sim, c = self.t(sim), sim.columns
        t = energy.trace('T').x
        pairs: list[tuple[str, tuple[str, ...], tuple[str, ...]]] = [
            ('sim.link_energy_mismatch_J', ('T', 'V'), ('kinetic', 'potential')),
            ('sim.spring_energy_mismatch_J', ('V_ke', 'V_he'), ('spring',)),
        ]
        for stat, ours, theirs in pairs:
            if not (set(ours) <= set(labels) and set(theirs) <= set(c)):
                continue
            mine = _resample(t, np.sum([energy.trace(k).y for k in ours], axis=0), t_sim)
            diff = np.abs(mine - np.sum([c[k] for k in theirs], axis=0))
            diff = diff[np.isfinite(diff)]
            self.stats[stat] = float(diff.max()) if diff.size else math.nan

    def _sim_energy(self, energy: Panel, joint: Panel) -> None:
        """The simulator's own energies and joint powers, beside ours, when the bag has them."""
        sim = self.get(TOPIC_SIM_ENERGY)
        if sim is None:
            return
        t, c = self.t(sim), sim.columns
        self.sources['energy'] = TOPIC_SIM_ENERGY
        pot = c.get('potential')
        finite = pot[np.isfinite(pot)] if pot is not None else np.array([])
        shift = -10.0 * math.floor(float(np.min(finite)) / 10.0) if finite.size else 0.0
        for label, key, offset in (
            ('T (sim)', 'kinetic', 0.0), ('V (sim)', 'potential', shift),
            ('V_e (sim)', 'spring', 0.0), ('E (sim, + motors)', 'total', shift),
        ):  # fmt: skip
            if key in c:
                energy.traces.append(Trace(label, t, c[key], offset=offset))
        if 'balance' in c:
            ok = c['balance'][np.isfinite(c['balance'])]
            self.stats['sim.energy_balance_drift_J'] = float(np.ptp(ok)) if ok.size else math.nan
        for name in ACTUATORS:
            key = f'power_joint_{name}'
            if key in c:
                joint.traces.append(Trace(f'P_{SHORT[name]} (sim)', t, c[key]))

    def column_torque(self) -> list[Panel]:
        pos = Panel('position_torque', 3, 0, 'Position-torque', 'theta_j [rad]', 'tau_j [N m]')
        vel = Panel('velocity_torque', 3, 1, 'Velocity-torque', 'omega_r [rad/s]', 'tau_j [N m]')
        acc = Panel(
            'acceleration_torque', 3, 2, 'Acceleration-torque', 'alpha_r [rad/s^2]',
            'tau_j [N m]',
        )  # fmt: skip
        defl = Panel(
            'deflection_torque', 3, 3, 'Deflection-torque', 'theta_e [rad]', 'tau_e [N m]'
        )
        cmd = self.commands()
        for name in ACTUATORS:
            p = self.params(name)
            k = SHORT[name]
            vd = velocity_diamond(p, self.voltage(name))
            ad = acceleration_diamond(p, self.voltage(name))
            a, pw = self.act[name], self.powers[name]
            if a is None or pw is None:
                for panel in (pos, vel, acc, defl):
                    panel.missing.append(state_topic(name))
            else:
                t, c = self.t(a), a.columns
                tau_e = self.spring_tau(name)
                tau_j = p.G_je * tau_e
                pos.traces.append(Trace(f'tau_{k}', c['joint_angle'], tau_j, 'points'))
                if cmd is not None:
                    tau_n = _resample(cmd[0], cmd[1][name], t)
                    pos.traces.append(Trace(f'tau_{k}n (cmd)', c['joint_angle'], tau_n, 'points'))
                vel.traces.append(Trace(f'tau_{k}', pw.rotor_velocity, tau_j, 'points'))
                acc.traces.append(Trace(f'tau_{k}', pw.rotor_acceleration, tau_j, 'points'))
                defl.traces.append(Trace(f'tau_{k}e', c['spring_deflection'], tau_e, 'points'))
                self.stats[f'{name}.velocity_diamond_inside'] = _fraction(
                    vd.contains(pw.rotor_velocity, tau_j), pw.rotor_velocity, tau_j
                )
                self.stats[f'{name}.acceleration_diamond_inside'] = _fraction(
                    ad.contains(pw.rotor_acceleration, tau_j), pw.rotor_acceleration, tau_j
                )
            outline = vd.polygon()
            vel.traces.append(Trace(f'diamond {k}', outline[:, 0], outline[:, 1], 'outline'))
            outline = ad.polygon()
            acc.traces.append(Trace(f'diamond {k}', outline[:, 0], outline[:, 1], 'outline'))
            theta = np.linspace(-p.max_deflection, p.max_deflection, 201)
            defl.traces.append(Trace(f'(4.4) {k}', theta, spring_torque(theta, p), 'outline'))
        if cmd is None:
            pos.missing.append(TOPIC_COMMAND)
        return [pos, vel, acc, defl]


def _fraction(inside: np.ndarray, x: FloatArray, y: FloatArray) -> float:
    """Share of the finite samples that lie inside (NaN when there are none)."""
    finite = np.isfinite(x) & np.isfinite(y)
    return float(np.mean(inside[finite])) if np.any(finite) else math.nan


_ANCHORS = (TOPIC_STATE, TOPIC_TRUTH, state_topic('knee'), state_topic('hip'))


def _namespace(namespace: str | None, topics: Iterable[str]) -> str:
    """'/ns' (or '') of the robot's topics: the given one, else found from the bag.

    ``None`` = detect: root if any anchor topic (robot_state, actuator states) is there at the
    root, else the one namespace in which they are; several candidates are an error naming
    them (choose one with ``namespace``).
    """
    if namespace is not None:
        return '/' + namespace.strip('/') if namespace.strip('/') else ''
    names = set(topics)
    if any(f'/{a}' in names for a in _ANCHORS):
        return ''
    found = sorted(
        {
            t[: -len(a) - 1]
            for t in names
            for a in _ANCHORS
            if t.endswith(f'/{a}') and len(t) > len(a) + 1
        }
    )
    if len(found) > 1:
        raise ValueError(f'the bag has the robot topics in several namespaces {found}: pick one')
    return found[0] if found else ''


def dashboard_data(
    bag: str | Path,
    robot: str | Path | RobotParams = 'design',
    *,
    namespace: str | None = None,
    time_source: TimeSource = 'header',
    supply_voltage: float | None = None,
    progress: bool | None = None,
    max_rate: float | None = None,
) -> Dashboard:
    """Read the bag and compute the data of every panel.

    ``robot``: a shipped description name ('design', 'as_built'), a YAML path or RobotParams
    (masses for the energies, HypoSEA parameters for powers, diamonds and the spring curve).
    ``namespace``: prefix of the robot's topics in the bag ('' = root, None = detect it from
    the topics, see ``_namespace``). ``supply_voltage`` [V]:
    the diamonds' V (default: each actuator's ``supply_voltage``). ``max_rate`` [Hz]: read at
    most that many messages per second of each topic (faster on long bags; contact events
    are always read whole); the panels then hold the decimated data.
    """
    params = robot if isinstance(robot, RobotParams) else load_robot(robot)
    if supply_voltage is not None and not supply_voltage > 0.0:
        raise ValueError(f'supply_voltage = {supply_voltage} V: must be > 0')
    with open_bag(bag) as opened:
        ns = _namespace(namespace, opened.topics)
        requests = _requests(ns)
        present = {t: r for t, r in requests.items() if t in opened.topics}
        optional = {f'{ns}/{t}' for t in _OPTIONAL_FIELDS}
        for topic in list(present):
            if topic == f'{ns}/{TOPIC_COMMAND}':
                continue  # columns by joint name, not fields
            have = set(opened.numeric_fields(topic))
            if topic in optional:  # read the fields this version of the message has
                present[topic] = {k: e for k, e in present[topic].items() if k in have}
            elif lacking := sorted(set(present[topic]) - have):
                raise ValueError(
                    f'{topic} ({opened.topics[topic].msgtype}) in {bag} lacks the field(s) '
                    f'{lacking}: recorded with another version of jimi_msgs?'
                )
        tables = opened.read(
            present,
            time_source=time_source,
            progress=progress,
            max_rate=max_rate,
            keep_all=[f'{ns}/{TOPIC_SIM_EVENTS}'],
        )
    builder = _Builder(tables, params, ns, supply_voltage)
    panels = (
        builder.column_motion()
        + builder.column_rotor()
        + builder.column_energy()
        + builder.column_torque()
    )
    for p in panels:
        p.missing = [f'{ns}/{m}'.lstrip('/') for m in dict.fromkeys(p.missing)]
    absent = sorted({m for p in panels for m in p.missing})
    if ns:
        builder.sources['namespace'] = ns
    return Dashboard(
        bag=str(bag),
        robot=params.name,
        panels=panels,
        sources=builder.sources,
        missing=absent,
        messages={t.lstrip('/'): len(tab) for t, tab in tables.items()},
        undecodable={t.lstrip('/'): tab.undecodable for t, tab in tables.items()},
        decimated={t.lstrip('/'): tab.decimated for t, tab in tables.items()},
        time_source={t.lstrip('/'): tab.time_source for t, tab in tables.items()},
        stats=builder.stats,
    )
