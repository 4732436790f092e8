"""Rigid-body quantities the controller needs, from Pinocchio, in one snapshot per step.

Configuration and velocity follow jimi_description.model: q = [x_h, z_h, theta_b, hip, knee]
[m, m, rad, rad, rad], v = dq/dt. Planar vectors are (x, z) in the world frame [m]. Angles and
angular momenta are thesis-CCW positive (rotation about world -y).

Virtual leg (5.4-5.5): r = p_foot - c, leg_angle = atan2(r_x, -r_z) (angle of the CoM->foot
vector from the downward vertical, positive when the foot is ahead of the CoM; this is the
jimi_msgs/RobotState convention, the thesis' theta_l has the opposite sign), leg_length = |r|.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np
from numpy.typing import NDArray
import pinocchio as pin

from jimi_control.errors import ControlParameterError, StateError
from jimi_description import planar
from jimi_description.model import IDX_BODY, IDX_HIP, IDX_KNEE, NQ, JimiModel, build_model
from jimi_description.params import RobotParams

FloatArray = NDArray[np.float64]


def finite(a: FloatArray) -> bool:
    """Every element of a small vector is finite (a NaN or inf makes the sum non-finite).

    Pure Python on the list: a few us less than np.all(np.isfinite(a)) per call, and the
    1 kHz step checks several vectors.
    """
    return math.isfinite(sum(np.asarray(a, dtype=float).tolist()))


XZ = np.array([0, 2])
"""Rows of a 3-D linear quantity that lie in the sagittal plane (world x and z)."""

ACTUATED = np.array([IDX_HIP, IDX_KNEE])
"""Velocity indices of the actuated joints (hip, knee)."""

SELECTION = np.zeros((2, NQ))
SELECTION[0, IDX_HIP] = SELECTION[1, IDX_KNEE] = 1.0
"""S: joint torques enter the dynamics as S^T tau (tau = [hip, knee] [N m])."""


@dataclass
class Snapshot:
    """Everything a control step uses, evaluated at one (q, v)."""

    q: FloatArray  # [m, m, rad, rad, rad]
    v: FloatArray  # [m/s, m/s, rad/s, rad/s, rad/s]
    M: FloatArray  # joint-space inertia (5x5) [kg, kg m, kg m^2]
    h: FloatArray  # C(q, v) v + g(q) + joint viscous friction (5) [N, N m]
    foot: FloatArray  # foot position (x, z) [m]
    foot_vel: FloatArray  # [m/s]
    J_foot: FloatArray  # d foot / dq (2x5)
    Jdot_v_foot: FloatArray  # foot acceleration at qdd = 0 [m/s^2]
    com: FloatArray  # CoM (x, z) [m]
    com_vel: FloatArray  # [m/s]
    J_com: FloatArray  # d com / dq (2x5)
    Jdot_v_com: FloatArray  # CoM acceleration at qdd = 0 [m/s^2]
    L_c: float  # angular momentum about the CoM, thesis CCW [kg m^2/s] (5.6)
    mass: float  # total mass [kg]

    @property
    def leg(self) -> FloatArray:
        """Virtual leg vector r = foot - CoM (x, z) [m]."""
        return self.foot - self.com

    @property
    def leg_vel(self) -> FloatArray:
        """dr/dt [m/s]."""
        return self.foot_vel - self.com_vel

    @property
    def leg_length(self) -> float:
        """|r| [m] (5.5)."""
        return float(np.hypot(*self.leg))

    @property
    def leg_angle(self) -> float:
        """Angle of r from the downward vertical, foot ahead positive [rad] (5.4)."""
        r = self.leg
        return float(np.arctan2(r[0], -r[1]))

    @property
    def body_angle(self) -> float:
        """theta_b [rad]."""
        return float(self.q[IDX_BODY])

    def com_torque(self, grf: FloatArray) -> float:
        """Torque of a ground reaction force (x, z) [N] at the foot about the CoM [N m]."""
        r = self.leg
        return float(r[0] * grf[1] - r[1] * grf[0])


BACKENDS = ('compiled', 'pinocchio')
"""How a snapshot is evaluated: jimi_description.planar (numba, default) or Pinocchio."""


class RobotDynamics:
    """Pinocchio model + one data workspace; `snapshot(q, v)` evaluates a control step.

    backend 'compiled' evaluates the same quantities with jimi_description.planar (one
    compiled call, ~50x cheaper than the dozen Pinocchio calls of the 'pinocchio' reference;
    test_control_dynamics.py holds the two equal).
    """

    def __init__(self, params: RobotParams, backend: str = 'compiled'):
        """Build the model from the robot description (joint damping b_j from the actuators)."""
        if backend not in BACKENDS:
            raise ControlParameterError(f'backend = {backend!r}: allowed {list(BACKENDS)}')
        self.backend = backend
        self.params = params
        self._planar = planar.Planar(params)
        self.jimi: JimiModel = build_model(params)
        self.model = self.jimi.model
        self.data = self.model.createData()
        self.mass = float(sum(inertia.mass for inertia in self.model.inertias))
        self.damping = np.zeros(NQ)
        for name, idx in (('hip', IDX_HIP), ('knee', IDX_KNEE)):
            if name in params.actuators:
                self.damping[idx] = params.actuators[name].b_j
        self._zero = np.zeros(NQ)
        self._kinematics = self.model.createData()  # leg_kinematics' own workspace

    def leg_kinematics(self, q: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Virtual leg r = foot - CoM (x, z) [m] at q, and dr/dq (2x5): positions only.

        A fraction of `snapshot`'s cost (no inertia, no velocities), for iterating on q (IK).
        """
        if self.backend == 'compiled':
            return self._planar.leg(np.asarray(q, dtype=float))
        model, data = self.model, self._kinematics
        pin.computeJointJacobians(model, data, q)  # also the forward kinematics
        pin.updateFramePlacements(model, data)
        frame = self.jimi.foot_frame
        lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        J_foot = pin.getFrameJacobian(model, data, frame, lwa)[XZ, :]
        J_com = pin.jacobianCenterOfMass(model, data, q, False)[XZ, :]
        leg = data.oMf[frame].translation[XZ] - data.com[0][XZ]
        return leg, J_foot - J_com

    def snapshot(self, q: FloatArray, v: FloatArray) -> Snapshot:
        """Evaluate M, h, foot and CoM kinematics and L_c at (q, v); refuses non-finite input."""
        q = np.asarray(q, dtype=float)
        v = np.asarray(v, dtype=float)
        if q.shape != (NQ,) or v.shape != (NQ,):
            raise StateError(f'q and v must have shape ({NQ},); got {q.shape}, {v.shape}')
        if not (finite(q) and finite(v)):
            raise StateError(f'non-finite state: q = {q}, v = {v}')
        if self.backend == 'compiled':
            return self._snapshot_compiled(q, v)
        model, data = self.model, self.data
        pin.computeAllTerms(model, data, q, v)  # M, nle, joint Jacobians, com, vcom, Jcom, hg
        M = np.array(data.M)
        M = np.triu(M) + np.triu(M, 1).T
        h = np.array(data.nle) + self.damping * v
        pin.forwardKinematics(model, data, q, v, self._zero)
        pin.updateFramePlacements(model, data)
        frame = self.jimi.foot_frame
        lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        J_foot = pin.getFrameJacobian(model, data, frame, lwa)[XZ, :]
        jdv_foot = pin.getFrameClassicalAcceleration(model, data, frame, lwa).linear[XZ]
        foot = data.oMf[frame].translation[XZ].copy()
        foot_vel = J_foot @ v
        J_com = np.array(data.Jcom)[XZ, :]
        pin.centerOfMass(model, data, q, v, self._zero)
        com = np.array(data.com[0])[XZ]
        com_vel = np.array(data.vcom[0])[XZ]
        jdv_com = np.array(data.acom[0])[XZ]
        hg = pin.computeCentroidalMomentum(model, data, q, v)
        return Snapshot(
            q=q.copy(),
            v=v.copy(),
            M=M,
            h=h,
            foot=foot,
            foot_vel=foot_vel,
            J_foot=J_foot,
            Jdot_v_foot=jdv_foot,
            com=com,
            com_vel=com_vel,
            J_com=J_com,
            Jdot_v_com=jdv_com,
            L_c=-float(hg.angular[1]),
            mass=self.mass,
        )

    def _snapshot_compiled(self, q: FloatArray, v: FloatArray) -> Snapshot:
        """`snapshot` by jimi_description.planar: views into one output array."""
        out = self._planar.evaluate(q, v)
        view = planar.block
        return Snapshot(
            q=q.copy(),
            v=v.copy(),
            M=planar.mass_matrix(out),
            h=view(out, planar.O_NLE, NQ) + self.damping * v,
            foot=view(out, planar.O_FOOT, 2),
            foot_vel=view(out, planar.O_FOOT_VEL, 2),
            J_foot=view(out, planar.O_J_FOOT, 2, NQ),
            Jdot_v_foot=view(out, planar.O_JDV_FOOT, 2),
            com=view(out, planar.O_COM, 2),
            com_vel=view(out, planar.O_COM_VEL, 2),
            J_com=view(out, planar.O_J_COM, 2, NQ),
            Jdot_v_com=view(out, planar.O_JDV_COM, 2),
            L_c=float(out[planar.O_L_C]),
            mass=self.mass,
        )

    def leg_ik(self, q: FloatArray, target: FloatArray, knee_sign: float) -> FloatArray:
        """[hip, knee] putting the leg at `target` (x, z) [m]: jimi_description.planar.leg_ik."""
        out = np.empty(2)
        planar.leg_ik(np.asarray(q, dtype=float), target, float(knee_sign), self._planar.P, out)
        return out

    def com_height(self, q: FloatArray) -> float:
        """CoM height [m] at configuration q."""
        q = np.asarray(q, dtype=float)
        if self.backend == 'compiled':
            return float(self._planar.evaluate(q, self._zero)[planar.O_COM + 1])
        return float(pin.centerOfMass(self.model, self.data, q)[2])
