"""Rigid-body evaluations of the robot state estimator, in its backend.

At a joint sample: the centroidal map, CoM, foot and foot Jacobian (Kinematics); for a Vicon
pose: the base that puts the body's CoM frame there; in stance: the ground force that the
measured joint torques imply (rigid contact, 3.34). backend 'pinocchio' is the reference;
'compiled' evaluates jimi_description.planar (the compiled EKF step computes the contact
force inside momentum_kernels.kinematics).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray
import pinocchio as pin

from jimi_description import planar
from jimi_description.model import IDX_BODY, IDX_HIP, IDX_KNEE, JimiModel, build_model
from jimi_description.params import RobotParams
from jimi_estimator.pose import Pose

FloatArray = NDArray[np.float64]
FRAMES = {'body': 'body_com', 'thigh': 'thigh_com', 'shank': 'shank_com'}  # Vicon bodies
_LINK_COM = {'body': 0, 'thigh': 1, 'shank': 2}  # planar.O_LINK_COM order


class Kinematics(NamedTuple):
    """The rigid-body quantities of one joint sample (at the filter's base pose)."""

    A_g: FloatArray  # centroidal map rows (p_x, p_z, L_y), 3x5
    com: FloatArray  # (x, z) [m]
    foot: FloatArray  # (x, z) [m]
    J_foot: FloatArray  # foot Jacobian rows (x, z), 2x5


class StateKinematics:
    """The model's rigid-body quantities the estimator needs (Pinocchio or planar)."""

    def __init__(self, params: RobotParams, compiled: bool):
        """Build the Pinocchio model once (one data workspace) and the packed planar robot."""
        self.params = params
        self.jimi: JimiModel = build_model(params)
        self.model = self.jimi.model
        self.data = self.model.createData()
        self.planar = planar.Planar(params)
        self.compiled = compiled
        self.frames = {b: self.model.getFrameId(f) for b, f in FRAMES.items()}
        self._out = np.empty(planar.N_OUT)

    def at(self, q: FloatArray) -> Kinematics:
        """Centroidal map, CoM, foot and foot Jacobian at q."""
        if self.compiled:
            out = self.planar.evaluate(q, np.zeros(self.model.nv))
            return Kinematics(
                planar.block(out, planar.O_A_G, 3, 5),
                planar.block(out, planar.O_COM, 2),
                planar.block(out, planar.O_FOOT, 2),
                planar.block(out, planar.O_J_FOOT, 2, 5),
            )
        model, data = self.model, self.data
        Ag = pin.computeCentroidalMap(model, data, q)[[0, 2, 4], :]
        com = np.array([data.com[0][0], data.com[0][2]])
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        foot = data.oMf[self.jimi.foot_frame].translation
        J = pin.getFrameJacobian(
            model, data, self.jimi.foot_frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )[[0, 2], :]
        return Kinematics(Ag, com, np.array([foot[0], foot[2]]), J)

    def base_from_pose(self, pose: Pose, joints: FloatArray) -> FloatArray:
        """[x_h, z_h, theta_b] that puts the body's CoM frame at the measured pose."""
        hip, knee = float(joints[0]), float(joints[1])
        theta_b = {'body': pose.theta, 'thigh': pose.theta - hip}.get(
            pose.body, pose.theta - hip - knee
        )
        q = np.zeros(self.model.nq)
        q[IDX_BODY], q[IDX_HIP], q[IDX_KNEE] = theta_b, hip, knee
        if self.compiled:
            out = self._out
            planar.evaluate(q, np.zeros(self.model.nv), self.planar.P, out)
            k = planar.O_LINK_COM + 2 * _LINK_COM[pose.body]
            return np.array([pose.x - out[k], pose.z - out[k + 1], theta_b])
        pin.framesForwardKinematics(self.model, self.data, q)
        p = self.data.oMf[self.frames[pose.body]].translation
        return np.array([pose.x - p[0], pose.z - p[2], theta_b])

    def contact_force(
        self, q: FloatArray, v: FloatArray, J: FloatArray, efforts: FloatArray | None
    ) -> FloatArray:
        """Ground force on the foot [N] (x, z) that keeps it fixed, or NaN without torques.

        Rigid contact (3.34): M a + b = S^T tau + J^T f and J a + Jdot v = 0, so
        f = -(J M^-1 J^T)^-1 (J M^-1 (S^T tau - b) + Jdot v), with the measured joint torques
        `efforts` (hip, knee) [N m] and the foot Jacobian J (rows x, z). It is the force the
        simulator's contact carries; it falls to zero at lift-off. Pinocchio only.
        """
        if efforts is None:
            return np.full(2, np.nan)
        model, data = self.model, self.data
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T  # crba fills the upper triangle
        b = pin.nonLinearEffects(model, data, q, v)
        pin.forwardKinematics(model, data, q, v, np.zeros(model.nv))
        drift = pin.getFrameClassicalAcceleration(
            model, data, self.jimi.foot_frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        ).linear[[0, 2]]
        tau = np.zeros(model.nv)
        tau[IDX_HIP], tau[IDX_KNEE] = efforts
        Minv_Jt = np.linalg.solve(M, J.T)
        rhs = J @ np.linalg.solve(M, tau - b) + drift
        return np.asarray(-np.linalg.solve(J @ Minv_Jt, rhs), dtype=float)
