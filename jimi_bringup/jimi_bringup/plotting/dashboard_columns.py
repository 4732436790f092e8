"""The dashboard's 16 panels (thesis Fig 3.8), computed from the tables read from a bag.

Column by column: joint and CoM motion, rotor motion, energy and power, torque relationships.
Derived quantities (energies, powers, motor diamonds) come from ``physics``.
"""

from __future__ import annotations

import math

import numpy as np

from jimi_bringup.plotting.bagread import Table, common_start_ns
from jimi_bringup.plotting.dashboard_sources import (
    ACTUATORS,
    EVENT_NAMES,
    LIFTOFF,
    ROBOT_FIELDS,
    SHORT,
    TOPIC_COMMAND,
    TOPIC_SIM_ENERGY,
    TOPIC_SIM_EVENTS,
    TOPIC_STATE,
    TOPIC_STATUS,
    TOPIC_TRUTH,
    TOUCHDOWN,
    estimate_topic,
    state_topic,
)
from jimi_bringup.plotting.panels import TIME_LABEL, Panel, Trace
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
from jimi_description.hyposea import spring_torque
from jimi_description.model import build_model
from jimi_description.params import ACTUATOR_NAMES, HypoSeaParams, RobotParams


def _resample(t_src: FloatArray, y_src: FloatArray, t_dst: FloatArray) -> FloatArray:
    """y_src linearly interpolated at t_dst; NaN outside the source's time span."""
    out = np.full(t_dst.shape, np.nan)
    if t_src.size == 0:
        return out
    inside = (t_dst >= t_src[0]) & (t_dst <= t_src[-1])
    out[inside] = np.interp(t_dst[inside], t_src, y_src)
    return out


def _fraction(inside: np.ndarray, x: FloatArray, y: FloatArray) -> float:
    """Share of the finite samples that lie inside (NaN when there are none)."""
    finite = np.isfinite(x) & np.isfinite(y)
    return float(np.mean(inside[finite])) if np.any(finite) else math.nan


class PanelBuilder:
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
        """The table of `topic` (relative to the namespace), None when absent or empty."""
        table = self.tables.get(f'{self.ns}/{topic}')
        return table if table is not None and len(table) else None

    def t(self, table: Table) -> FloatArray:
        """The table's times from the bag's common start [s]."""
        return table.t(self.t0)

    def params(self, name: str) -> HypoSeaParams:
        """The HypoSEA parameters of actuator `name` (ValueError if the robot has none)."""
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
        """The diamonds' supply voltage of actuator `name` [V]."""
        return (
            self.params(name).supply_voltage
            if self.supply_voltage is None
            else self.supply_voltage
        )

    # -- one method per column ------------------------------------------------------------
    def column_motion(self) -> list[Panel]:
        """Column 1: joint angles, velocities, torques and GRFs, CoM momenta."""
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
        """Column 2: rotor angles and velocities, controller phase, CoM torque."""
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
            for value, name in EVENT_NAMES.items():
                self.stats[f'sim.events.{name}'] = float(np.count_nonzero(kind == value))
            known = np.isin(kind, list(EVENT_NAMES))
            self.stats['sim.events.other'] = float(np.count_nonzero(~known))
        if self.state is None:
            com.missing.append(TOPIC_STATE)
        else:
            t = self.t(self.state)
            com.traces.append(Trace('dL_c/dt', t, derivative(self.state.columns['l_c'], t)))
        return [angle, vel, sigma, com]

    def column_energy(self) -> list[Panel]:
        """Column 3: deflections, mechanical energies, joint and rotor/spring powers."""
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
        q = np.column_stack([c[f] for f in ROBOT_FIELDS[:5]])
        qd = np.column_stack([c[f] for f in ROBOT_FIELDS[5:10]])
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
        """Column 4: position-, velocity-, acceleration- and deflection-torque relations."""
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
