"""jimi_sim's Simulator as a scenario Plant, with ideal or HypoSEA actuators.

With `actuators='hyposea'` the plant closes the HypoSEA torque loop (hyposea_torque.py,
4.25-4.29) at every simulator step on the simulator's exact actuator state
(`Simulator.actuator_truth`), so the controller's joint torques become motor voltages, go
through the RL circuit, the rotor, the gears and the nonlinear spring (thesis chapter 4).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from jimi_common.contact import Contact
from jimi_control.controller import EstimatedState
from jimi_control.errors import PlantError
from jimi_control.hyposea_torque import (
    MODE_DISABLED,
    ActuatorMeasurement,
    HypoSeaTorqueController,
    TorqueGains,
)
from jimi_description.params import RobotParams
from jimi_sim.errors import SimStateError
from jimi_sim.physics import Box, SimConfig, Simulator, SlipEpisode, TerrainConfig
from jimi_sim.physics.types import EventKind

FloatArray = NDArray[np.float64]
NAMES = ('hip', 'knee')


class JimiSimPlant:
    """jimi_sim.physics.Simulator behind the scenario Plant protocol."""

    def __init__(
        self,
        robot: RobotParams,
        step_x: float = math.inf,
        step_height: float = 0.0,
        actuators: str = 'ideal',
        initial: str = 'drop',
        substeps: int = 1,
        torque_gains: TorqueGains | None = None,
        friction_slip: bool = False,
    ):
        """Rigid ground; optional step of `step_height` [m] from `step_x` [m].

        friction_slip: the foot slides where sticking would leave the friction cone (else the
        simulator only reports such forces and keeps the foot pinned).
        """
        boxes: tuple[Box, ...] = ()
        if step_height > 0.0 and math.isfinite(step_x):
            boxes = (Box(step_x, step_x + 100.0, step_height),)
        self.substeps = max(1, substeps)
        self.dt = 1e-3 / self.substeps
        cfg = SimConfig(
            dt=self.dt,
            contact='rigid',
            actuators=actuators,
            terrain=TerrainConfig(boxes=boxes),
            friction_slip=friction_slip,
        )
        self.sim = Simulator(robot, cfg)
        self.sim.reset(initial)
        self.hyposea = actuators == 'hyposea'
        self.loops = (
            {n: HypoSeaTorqueController(robot.actuators[n], torque_gains) for n in NAMES}
            if self.hyposea
            else {}
        )
        self.torque_errors: list[float] = []  # |tau_joint - tau_desired| in stance [N m]

    @property
    def t(self) -> float:
        """Simulated time [s]."""
        return self.sim.t

    def state(self) -> EstimatedState:
        """Ground truth."""
        s = self.sim
        return EstimatedState(
            stamp=s.t,
            q=np.array(s.q, dtype=float),
            v=np.array(s.v, dtype=float),
            contact=Contact.STANCE if s.in_contact else Contact.FLIGHT,
            grf=np.array(s.grf, dtype=float),
        )

    def apply(self, tau: FloatArray, duration: float) -> None:
        """Advance `duration` [s]: torques directly, or through the HypoSEA torque loop."""
        n = max(1, round(duration / self.dt))
        for _ in range(n):
            if not self.hyposea:
                self._step({'hip': float(tau[0]), 'knee': float(tau[1])})
                continue
            u = {}
            for k, name in enumerate(NAMES):
                a = self.sim.actuator_truth(name)
                meas = ActuatorMeasurement(
                    stamp=self.sim.t,
                    joint_angle=a.joint_angle,
                    spring_deflection=a.spring_deflection,
                    rotor_velocity=a.rotor_velocity,
                    rotor_angle=a.rotor_angle,
                    motor_current=a.motor_current,
                    bus_voltage=a.bus_voltage,
                )
                cmd = self.loops[name].step(self.sim.t, float(tau[k]), meas)
                u[name] = 0.0 if cmd.mode == MODE_DISABLED else cmd.v_md
                if self.sim.in_contact:
                    self.torque_errors.append(abs(a.spring_torque - float(tau[k])))
            self._step(u)

    def _step(self, u: dict[str, float]) -> None:
        try:
            self.sim.step(u)
        except SimStateError as exc:
            raise PlantError(f'jimi_sim: {exc}') from None

    def push(self, impulse_x: float) -> None:
        """Horizontal impulse [N s] on the torso CoM (applied in the next step)."""
        self.sim.push(impulse_x, 0.0)

    def com(self) -> FloatArray:
        """CoM (x, z) [m]."""
        rs = self.sim.robot_state()
        return np.array([rs.com_x, rs.com_z])

    def slips(self) -> list[SlipEpisode] | None:
        """The foot's slides so far; None when sliding is not simulated (friction_slip off)."""
        return self.sim.slips if self.sim.config.friction_slip else None

    def cone_violations(self) -> int:
        """Stance steps outside the cone plus impact impulses outside it (jimi_sim's count)."""
        stance, _ = self.sim.friction_report
        impacts = sum(
            1
            for e in self.sim.events
            if e.kind == EventKind.FRICTION_VIOLATION and 'impact' in e.detail
        )
        return stance + impacts
