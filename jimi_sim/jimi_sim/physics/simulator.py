"""The hybrid rigid-body + HypoSEA simulator of JIMI (thesis 3.4-3.6, 4.2-4.6).

`Simulator` is the facade the nodes, emulators and tests use; the parts behind it:
    layout.py          the flat state vector (q, v, both HypoSEAs, bus, energy accumulators)
    plant.py           dx/dt in one contact mode (Pinocchio or compiled) and its RK4
    hybrid.py          guards, event location (Brent), impact map (3.43), mode transitions
    monitors.py        friction cone, bus over-voltage and fall checks after each step
    pushes.py          scheduled impulses and forces on the torso
    initial_states.py  the named initial states and the state vector they give
    readouts.py        energies, powers, actuator truth, the RobotState fields
The energy accumulators are integrated by the same RK4 as the state, so the energy balance
(`Energies.balance`) holds to the integrator's truncation error.
"""

from __future__ import annotations

from dataclasses import replace
import math
from typing import Any

from jimi_description.model import thesis_to_model
from jimi_description.params import ACTUATOR_NAMES, RobotParams
from jimi_sim.errors import SimConfigError, SimInputError, SimStateError
from jimi_sim.physics import readouts
from jimi_sim.physics.config import SimConfig
from jimi_sim.physics.hybrid import HybridAutomaton
from jimi_sim.physics.initial_states import load_initial_states, named_state, state_vector
from jimi_sim.physics.layout import IACT, IBUS, IQ, IV
from jimi_sim.physics.monitors import StepMonitors
from jimi_sim.physics.plant import PlantDynamics
from jimi_sim.physics.pushes import PushSchedule
from jimi_sim.physics.slips import SlipEpisode, slip_episodes
from jimi_sim.physics.types import (
    ActuatorTruth,
    ContactEvent,
    ContactMode,
    Energies,
    FloatArray,
    Powers,
    RobotStateData,
    SimState,
)

__all__ = ['Simulator', 'load_initial_states']


class Simulator:
    """Planar JIMI with rigid/soft ground, ideal or HypoSEA actuators, pushes and terrain.

    Create one per simulation; `reset()` then `step(u)` at `config.dt`.
    """

    def __init__(self, robot: RobotParams, config: SimConfig | None = None) -> None:
        """Build the model once; refuse inconsistent settings (SimConfigError)."""
        self.config = config if config is not None else SimConfig()
        self.config.validate()
        cfg = self.config
        self.source_robot = robot  # as given (with_config starts from it again)
        if cfg.plane_tilt >= 0.0:  # a backboard tilt of its own, not the description's (7.2)
            robot = replace(robot, plane_tilt=cfg.plane_tilt)
        self.robot = robot  # as simulated (its plane_gravity is the simulated one)
        self._hyposea = cfg.actuators == 'hyposea'
        if self._hyposea:
            missing = [n for n in ACTUATOR_NAMES if n not in robot.actuators]
            if missing:
                raise SimConfigError(
                    f"actuators = 'hyposea' needs actuator parameters for {missing} "
                    f'in robot description {robot.name!r}'
                )
        self.plant = PlantDynamics(robot, cfg)
        self.jimi = self.plant.jimi
        self._events: list[ContactEvent] = []
        self._automaton = HybridAutomaton(self.plant, cfg, self._events)
        self._monitors = StepMonitors(robot, cfg, self._automaton, self._events)
        self._pushes = PushSchedule()
        self._harness_anchor: tuple[float, float] | None = None  # (x, rope rest z) [m]
        # (state array, input, mode, torques): joint_torques() once per state (boards, sensors)
        self._torque_cache: tuple[Any, ...] = (None, 0.0, 0.0, None, (0.0, 0.0))
        self._initial_states = load_initial_states(cfg.initial_states_file)
        self._x: FloatArray  # layout.py; set by reset()
        self._mode = ContactMode.FLIGHT
        self._t = 0.0
        self._steps = 0
        self.reset('standing' if 'standing' in self._initial_states else None)

    # ------------------------------------------------------------------ state access
    @property
    def t(self) -> float:
        """Simulated time since reset [s]."""
        return self._t

    @property
    def q(self) -> FloatArray:
        """Model configuration [x_hip, z_hip, theta_body, hip, knee] (a copy)."""
        return self._x[IQ].copy()

    @property
    def v(self) -> FloatArray:
        """Model velocity (a copy)."""
        return self._x[IV].copy()

    @property
    def x(self) -> FloatArray:
        """The full integrated state vector (a copy; layout in physics/layout.py)."""
        return self._x.copy()

    @property
    def mode(self) -> ContactMode:
        """The current hybrid contact mode."""
        return self._mode

    @property
    def in_contact(self) -> bool:
        """True in stance (stick, slip or loaded soft ground contact)."""
        return self._mode != ContactMode.FLIGHT and self._mode != ContactMode.SOFT_FREE

    @property
    def grf(self) -> tuple[float, float]:
        """Ground reaction force on the foot, world [F_x, F_z] [N] at the current state."""
        if not self.in_contact:
            return (0.0, 0.0)
        _, lx, lz = self.plant.deriv(self._x, self._mode)
        return (lx, lz)

    @property
    def events(self) -> tuple[ContactEvent, ...]:
        """Every event since reset, in time order."""
        return tuple(self._events)

    @property
    def event_count(self) -> int:
        """Number of events since reset (use events[n:] to read the new ones)."""
        return len(self._events)

    @property
    def steps(self) -> int:
        """Steps taken since reset."""
        return self._steps

    @property
    def slips(self) -> list[SlipEpisode]:
        """The foot's slip episodes since reset (friction_slip; none without it)."""
        return slip_episodes(self._events)

    @property
    def friction_report(self) -> tuple[int, float]:
        """(steps whose stance force was outside the cone, largest |F_x|/(mu F_z) seen)."""
        return self._monitors.friction_violations, self._monitors.max_friction_ratio

    @property
    def fallen(self) -> bool:
        """A knee, hip or head went below the terrain since reset (a FALL event)."""
        return self._monitors.fallen

    @property
    def zeno_steps(self) -> int:
        """Steps cut short by an event storm since reset (reported as ZENO events)."""
        return self._automaton.zeno_steps

    @property
    def bus_voltage(self) -> float:
        """Motor bus voltage [V]."""
        return float(self._x[IBUS])

    @property
    def initial_state_names(self) -> tuple[str, ...]:
        """Names reset() accepts."""
        return tuple(self._initial_states)

    def foot_position(self) -> tuple[float, float]:
        """World (x, z) of the point foot [m]."""
        xf, zf, *_ = self.plant.foot(self._x)
        return xf, zf

    def foot_velocity(self) -> tuple[float, float]:
        """World velocity of the foot [m/s]."""
        return self.plant.foot_velocity(self._x)

    # ------------------------------------------------------------------ stepping
    def _set_input(self, u: Any) -> None:
        if u is None:
            return
        try:
            values = [float(u[n]) for n in ACTUATOR_NAMES]
        except (KeyError, TypeError, ValueError) as exc:
            raise SimInputError(
                f'step input must map {list(ACTUATOR_NAMES)} to numbers, got {u!r} ({exc})'
            ) from None
        if not (math.isfinite(values[0]) and math.isfinite(values[1])):
            raise SimInputError(f'step input must be finite, got {u!r}')
        if self._hyposea and self.config.hyposea_input == 'duty':
            values = [max(-1.0, min(1.0, val)) for val in values]
        self.plant.u[0], self.plant.u[1] = values

    def _apply_pushes(self) -> None:
        """Impulses due in this step act now; forces held over the step (ZOH)."""
        impulses, self.plant.push_force = self._pushes.due(self._t, self.config.dt)
        if self._harness_anchor is not None:
            fx, fz, torque = self._harness_wrench()
            px, pz = self.plant.push_force
            self.plant.push_force = (px + fx, pz + fz)
            self.plant.push_torque = torque
        for px, pz in impulses:
            self._mode = self._automaton.apply_impulse(self._x, self._mode, self._t, px, pz)
            self._torque_cache = (None, 0.0, 0.0, None, (0.0, 0.0))  # x changed in place

    def _torso_com(self) -> tuple[float, float, float, float]:
        """World position [m] and velocity [m/s] of the torso CoM: (x, z, vx, vz)."""
        q, v = self._x[IQ], self._x[IV]
        ab, sb, cb = self.plant.ab, math.sin(q[2]), math.cos(q[2])
        return (
            float(q[0] - ab * sb), float(q[1] + ab * cb),
            float(v[0] - ab * cb * v[2]), float(v[1] - ab * sb * v[2]),
        )  # fmt: skip

    def _harness_wrench(self) -> tuple[float, float, float]:
        """The harness's force on the torso CoM (F_x, F_z) [N] and torque [N m] now.

        The rope pulls only (tension >= 0); its rest length makes the robot hang where it was
        reset (HarnessConfig).
        """
        h = self.config.harness
        assert self._harness_anchor is not None
        x0, z_rest = self._harness_anchor
        x, z, vx, vz = self._torso_com()
        fz = max(0.0, h.stiffness * (z_rest - z) - h.damping * vz)
        fx = -h.stiffness * (x - x0) - h.damping * vx
        torque = -h.angular_stiffness * float(self._x[IQ][2]) - h.angular_damping * float(
            self._x[IV][2]
        )
        return fx, fz, torque

    def step(self, u: Any = None) -> None:
        """Advance one step dt with input u held (zero-order hold).

        u maps 'hip' and 'knee' to joint torques [N m] (actuators='ideal') or to motor
        voltages [V] / PWM duties [-1, 1] (actuators='hyposea', config.hyposea_input);
        None keeps the previous input.
        """
        self._set_input(u)
        self._apply_pushes()
        dt = self.config.dt
        t0 = self._t
        x, mode = self._automaton.advance(self._x, self._mode, t0, dt)
        plant = self.plant
        if not plant.regen and x[IBUS] < plant.v_nominal:
            x[IBUS] = plant.v_nominal
        if not plant.all_finite(x):
            raise SimStateError(f'non-finite state at t = {t0 + dt:.6f} s: {x}')
        self._x = x
        self._mode = mode
        self._steps += 1
        self._t = self._steps * dt
        self._monitors.check(x, mode, self._t)

    # ------------------------------------------------------------------ reset / pushes
    def reset(self, initial: str | SimState | None = 'standing') -> None:
        """Reset time, events and state to a named initial state or an explicit SimState."""
        if initial is None:
            state = SimState(q=tuple(thesis_to_model(0.0, 0.0, 0.0, 0.0, 0.5, self.robot)))
        elif isinstance(initial, SimState):
            state = initial
        else:
            state = named_state(
                self._initial_states, initial, self.robot, self.config.terrain, self._hyposea
            )
        x = state_vector(state, self.robot, self._hyposea, self.plant.v_nominal)
        if not self.plant.all_finite(x):
            raise SimStateError(f'initial state is not finite: {state}')
        self._x = x
        self._t = 0.0
        self._steps = 0
        self._events.clear()
        self._pushes.clear()
        self.plant.push_force = (0.0, 0.0)
        self.plant.push_torque = 0.0
        self._harness_anchor = None
        if self.config.harness.enabled:  # hung where it starts: weight = cord force there
            x_c, z_c, _, _ = self._torso_com()
            weight = self.robot.total_mass * self.robot.plane_gravity
            self._harness_anchor = (x_c, z_c + weight / self.config.harness.stiffness)
        self.plant.u = [0.0, 0.0]
        self._automaton.reset()
        self._monitors.reset()
        xf, zf = self.foot_position()
        if state.contact == 'stance':
            h = self.config.terrain.height(xf)
            if abs(zf - h) > 1e-9:
                raise SimStateError(
                    f'stance initial state has the foot at z = {zf:.6f} m, terrain at {h:.6f} m'
                )
            self.plant.anchor = (xf, zf)
            self._mode = ContactMode.SOFT if self.config.contact == 'soft' else ContactMode.STICK
        elif state.contact == 'flight':
            self._mode = ContactMode.FLIGHT
        else:
            raise SimStateError(f"initial contact = {state.contact!r}: allowed 'flight', 'stance'")

    def state(self) -> SimState:
        """The current state as a SimState (reset(sim.state()) restores it, not the events)."""
        x = self._x
        acts = (
            {
                n: tuple(float(c) for c in x[IACT[k] : IACT[k] + 3])
                for k, n in enumerate(ACTUATOR_NAMES)
            }
            if self._hyposea
            else {}
        )
        return SimState(
            tuple(float(c) for c in x[IQ]),
            tuple(float(c) for c in x[IV]),
            'stance' if self.in_contact else 'flight',
            acts,  # type: ignore[arg-type]
            float(x[IBUS]),
        )

    def push(
        self, force_x: float, force_z: float, duration: float = 0.0, delay: float = 0.0
    ) -> None:
        """Schedule a push on the torso CoM: impulse [N s] if duration == 0, else force [N]."""
        self._pushes.add(force_x, force_z, duration, delay, self._t)

    # ------------------------------------------------------------------ read-outs
    def energies(self) -> Energies:
        """Stored energies now and the integrated work/dissipation since reset [J]."""
        return readouts.energies(self.plant, self._x, self._mode, self._automaton)

    def powers(self) -> Powers:
        """Instantaneous powers [W] at the current state with the held input."""
        return readouts.powers(self.plant, self._x, self._mode)

    def joint_torques(self) -> tuple[float, float]:
        """Torques acting on the hip and knee joints now, incl. joint friction [N m]."""
        u = self.plant.u
        key = (self._x, u[0], u[1], self._mode)
        cached = self._torque_cache
        if cached[0] is key[0] and cached[1:4] == key[1:4]:
            return cached[4]
        self.plant.deriv(self._x, self._mode)
        tau = self.plant.joint_tau
        torques = (float(tau[0]), float(tau[1]))
        self._torque_cache = (*key, torques)
        return torques

    def actuator_truth(self, name: str) -> ActuatorTruth:
        """Exact state of the HypoSEA `name` (ideal mode: joint values, zero electrics)."""
        if name not in ACTUATOR_NAMES:
            raise SimInputError(f'actuator {name!r}: allowed {list(ACTUATOR_NAMES)}')
        k = ACTUATOR_NAMES.index(name)
        return readouts.actuator_truth(self.plant, self._x, k, name, self.joint_torques()[k])

    def robot_state(self) -> RobotStateData:
        """Ground truth in the fields of jimi_msgs/RobotState."""
        return readouts.robot_state(self.plant, self._x, self.in_contact, self.grf)

    def with_config(self, **changes: Any) -> Simulator:
        """A new simulator of the same robot with some settings changed."""
        return Simulator(self.source_robot, replace(self.config, **changes))
