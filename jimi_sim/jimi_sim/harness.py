"""A small rigid-contact simulator of JIMI, the controller's own test harness.

jimi_sim.physics is the suite's simulator; this harness exists so the controller can be
developed and tested on its own (and cross-checked against jimi_sim). It is deliberately
simple, but it is the thesis' contact model (3.34-3.43):
- flight: M qdd + h = S^T tau (h includes the joint viscous friction b_j);
- touch-down when the foot reaches the ground moving down: inelastic impact map
  v+ = v- - M^-1 J^T (J M^-1 J^T)^-1 J v- (3.36-3.43);
- stance: the foot is pinned (Lagrange multipliers, 3.34-3.35, with Baumgarte stabilization);
  lift-off when the vertical GRF would become negative;
- every stance force and impact impulse is checked against the friction cone (3.4.7) and a
  violation is counted (the foot is kept pinned: the count is the test's verdict);
- optional terrain: a step of `step_height` [m] beginning at x = `step_x` [m];
- `push(impulse)`: a horizontal impulse [N s] on the torso CoM.
Semi-implicit Euler at `dt` [s] (default 0.25 ms).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
import pinocchio as pin

from jimi_control.dynamics import SELECTION, XZ
from jimi_description.model import build_model, thesis_to_model
from jimi_description.params import RobotParams

FloatArray = NDArray[np.float64]


@dataclass
class HarnessConfig:
    """Harness settings."""

    dt: float = 2.5e-4  # integration step [s]
    step_x: float = float('inf')  # terrain step start [m]
    step_height: float = 0.0  # terrain step height [m]
    baumgarte: float = 200.0  # contact drift correction natural frequency [rad/s]
    cone_tolerance: float = 1.0  # |F_x| - mu F_z above this [N] counts as a cone violation


class HarnessSim:
    """Planar JIMI on rigid ground (see module doc)."""

    def __init__(self, params: RobotParams, config: HarnessConfig | None = None):
        """The plant is `params` (the controller may use a different model)."""
        self.params = params
        self.cfg = config or HarnessConfig()
        self.jm = build_model(params)
        self.model = self.jm.model
        self.data = self.model.createData()
        self.mu = params.ground.friction
        self.damping = np.zeros(5)
        self.damping[3] = params.actuators['hip'].b_j if 'hip' in params.actuators else 0.0
        self.damping[4] = params.actuators['knee'].b_j if 'knee' in params.actuators else 0.0
        self.t = 0.0
        self.q = np.zeros(5)
        self.v = np.zeros(5)
        self.in_contact = False
        self.anchor = np.zeros(2)
        self.grf = np.zeros(2)
        self.cone_violations = 0  # stance forces and impact impulses outside the cone
        self.impact_violations = 0  # of which impact impulses
        self.max_friction_ratio = 0.0
        self.touchdowns = 0
        self.liftoffs = 0

    def ground_height(self, x: float) -> float:
        """Terrain height at x [m]."""
        return self.cfg.step_height if x >= self.cfg.step_x else 0.0

    def reset_drop(self, height: float = 0.15, hip: float = 0.5, knee: float = -1.0) -> None:
        """The robot in the air, foot `height` [m] above the ground, at rest."""
        theta_b = 0.0
        theta_t = theta_b + hip
        theta_s = theta_t + knee
        self.q = thesis_to_model(theta_s, theta_t, theta_b, 0.0, height, self.params)
        self.v = np.zeros(5)
        self.in_contact = False
        self.t = 0.0

    def _foot(self, q: FloatArray, v: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        pin.forwardKinematics(self.model, self.data, q, v)
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        J = pin.getFrameJacobian(self.model, self.data, self.jm.foot_frame, lwa)[XZ, :]
        p = self.data.oMf[self.jm.foot_frame].translation[XZ].copy()
        return p, J, J @ v

    def _check_cone(self, force: FloatArray, impact: bool = False) -> None:
        if force[1] > -1e-9:
            if force[1] > 0.05 * self.params.total_mass * self.params.plane_gravity:
                self.max_friction_ratio = max(self.max_friction_ratio, abs(force[0]) / force[1])
            if abs(force[0]) - self.mu * force[1] > self.cfg.cone_tolerance:
                self.cone_violations += 1
                if impact:
                    self.impact_violations += 1

    def push(self, impulse_x: float) -> None:
        """Horizontal impulse [N s] on the torso CoM (projected on the contact if in stance)."""
        pin.computeJointJacobians(self.model, self.data, self.q)
        pin.updateFramePlacements(self.model, self.data)
        lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        Jb = pin.getFrameJacobian(self.model, self.data, self.jm.body_com_frame, lwa)[XZ, :]
        M = pin.crba(self.model, self.data, self.q)
        M = np.triu(M) + np.triu(M, 1).T
        self.v = self.v + np.linalg.solve(M, Jb.T @ np.array([impulse_x, 0.0]))
        if self.in_contact:
            self._impact(M)

    def _impact(self, M: FloatArray) -> None:
        _, J, _ = self._foot(self.q, self.v)
        Minv_Jt = np.linalg.solve(M, J.T)
        impulse = -np.linalg.solve(J @ Minv_Jt, J @ self.v)
        self._check_cone(impulse, impact=True)
        self.v = self.v + Minv_Jt @ impulse

    def step(self, tau: FloatArray, duration: float) -> None:
        """Advance `duration` [s] holding the joint torques tau [hip, knee] [N m]."""
        n = max(1, round(duration / self.cfg.dt))
        dt = duration / n
        gen = SELECTION.T @ np.asarray(tau, dtype=float)
        for _ in range(n):
            M = pin.crba(self.model, self.data, self.q)
            M = np.triu(M) + np.triu(M, 1).T
            h = pin.nonLinearEffects(self.model, self.data, self.q, self.v) + self.damping * self.v
            a = None
            if self.in_contact:
                p, J, pdot = self._foot(self.q, self.v)
                pin.forwardKinematics(self.model, self.data, self.q, self.v, np.zeros(5))
                lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
                jdv = pin.getFrameClassicalAcceleration(
                    self.model, self.data, self.jm.foot_frame, lwa
                ).linear[XZ]
                w = self.cfg.baumgarte
                rhs_c = -jdv - 2.0 * w * pdot - w * w * (p - self.anchor)
                K = np.block([[M, -J.T], [J, np.zeros((2, 2))]])
                sol = np.linalg.solve(K, np.concatenate([gen - h, rhs_c]))
                force = sol[5:]
                if force[1] <= 0.0:
                    self.in_contact = False
                    self.liftoffs += 1
                    self.grf = np.zeros(2)
                else:
                    self._check_cone(force)
                    self.grf = force
                    a = sol[:5]
            if a is None:
                a = np.linalg.solve(M, gen - h)
                self.grf = np.zeros(2)
            self.v = self.v + a * dt
            self.q = self.q + self.v * dt
            self.t += dt
            if not self.in_contact:
                p, _, pdot = self._foot(self.q, self.v)
                if p[1] <= self.ground_height(p[0]) and pdot[1] < 0.0:
                    self.in_contact = True
                    self.touchdowns += 1
                    self.anchor = p.copy()  # pin where it touched (no drift correction kick)
                    self._impact(M)
