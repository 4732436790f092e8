"""What the simulator checks after every step: friction cone, bus voltage, falls.

Each check reports through the shared event list once per episode (entering a violation,
crossing the bus limit, the first fall) and keeps its counters for `Simulator` read-outs.
"""

from __future__ import annotations

import math

from jimi_description.params import RobotParams
from jimi_sim.physics.config import SimConfig
from jimi_sim.physics.hybrid import HINT_CONE_RATIO, HybridAutomaton
from jimi_sim.physics.layout import IBUS
from jimi_sim.physics.types import ContactEvent, ContactMode, EventKind, FloatArray


class StepMonitors:
    """Friction-cone (3.4.7), bus over-voltage (4.6.4) and fall checks at each step's end."""

    def __init__(
        self,
        robot: RobotParams,
        config: SimConfig,
        automaton: HybridAutomaton,
        events: list[ContactEvent],
    ) -> None:
        self.robot = robot
        self.config = config
        self.automaton = automaton
        self.plant = automaton.plant
        self.events = events
        self._thigh, self._body = robot.thigh.length, robot.body.length  # [m], fall check
        self.reset()

    def reset(self) -> None:
        """Zero the counters and forget open violations."""
        self.friction_violations = 0  # steps whose stance force was outside the cone
        self.max_friction_ratio = 0.0  # largest |F_x| / (mu F_z) seen [-]
        self.in_violation = False
        self.overvoltage = False
        self.fallen = False  # a knee, hip or head went below the terrain (FALL event)

    def check(self, x: FloatArray, mode: ContactMode, t: float) -> None:
        """Run every check on the state x [layout.py] in mode at time t [s]."""
        self._check_stance_forces(x, mode, t)
        self._check_bus(x, t)
        self._check_fall(x, t)

    def _foot_position(self, x: FloatArray) -> tuple[float, float]:
        xf, zf, *_ = self.plant.foot(x)
        return xf, zf

    def _check_stance_forces(self, x: FloatArray, mode: ContactMode, t: float) -> None:
        """Friction-cone check on the stance force at the end of the step (3.4.7)."""
        if mode == ContactMode.FLIGHT or mode == ContactMode.SOFT_FREE:
            self.in_violation = False
            return
        p = self.plant
        cached, lx, lz, approx = self.automaton.glam
        if cached is not x or (approx and (lz <= 0.0 or abs(lx) >= HINT_CONE_RATIO * p.mu * lz)):
            _, lx, lz = p.deriv(x, mode)
        if mode == ContactMode.SLIP or lz <= 0.0:
            return
        ratio = abs(lx) / (p.mu * lz)
        if ratio > self.max_friction_ratio:
            self.max_friction_ratio = ratio
        if ratio > 1.0:
            self.friction_violations += 1
            if not self.in_violation:
                why = 'stance force outside the friction cone'
                foot = self._foot_position(x)
                self.events.append(ContactEvent.friction_violation(t, foot, (lx, lz), ratio, why))
            self.in_violation = True
        else:
            self.in_violation = False

    def _check_fall(self, x: FloatArray, t: float) -> None:
        """Report a fall once (FALL event, `fallen`): a knee, hip or head below the terrain.

        Only the foot touches the ground in this model (as in the thesis).
        """
        if self.fallen:
            return
        tt = x[2] + x[3]
        hip_x, hip_z = x[0], x[1]
        lt, body = self._thigh, self._body
        knee_x = hip_x + lt * math.sin(tt)
        knee_z = hip_z - lt * math.cos(tt)
        head_x = hip_x - body * math.sin(x[2])
        head_z = hip_z + body * math.cos(x[2])
        height = self.config.terrain.height
        for name, px, pz in (
            ('knee', knee_x, knee_z),
            ('hip', hip_x, hip_z),
            ('head', head_x, head_z),
        ):
            if pz < height(px):
                self.fallen = True
                xf, zf = self._foot_position(x)
                self.events.append(
                    ContactEvent(EventKind.FALL, t, xf, zf, detail=f'{name} below ground')
                )
                return

    def _check_bus(self, x: FloatArray, t: float) -> None:
        vbus = x[IBUS]
        over = vbus > self.plant.v_max
        if over and not self.overvoltage:
            xf, zf = self._foot_position(x)
            self.events.append(
                ContactEvent(EventKind.BUS_OVERVOLTAGE, t, xf, zf, detail=f'bus {vbus:.2f} V')
            )
        self.overvoltage = over
