"""Pinocchio model of planar JIMI, built from a RobotParams (one builder for every package).

Configuration (nq = nv = 5), in the suite's convention (jimi_msgs/RobotState):
    q = [x_h, z_h, theta_b, hip, knee]
- (x_h, z_h): position of the hip joint in the world x-z plane [m];
- theta_b: body angle from the vertical, thesis CCW positive = rotation about world -y [rad];
- hip = theta_t - theta_b, knee = theta_s - theta_t: the joint angles conjugate to the joint
  torques of the incidence matrix D_j (3.25-3.26) [rad].
Every revolute axis is -y, so a positive coordinate is a thesis-CCW rotation; the base is a
composite joint (prismatic x, prismatic z, revolute about -y) rooted at the hip.

Frames: 'body_com', 'hip', 'knee', 'foot' (the point foot), plus the link CoMs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
import pinocchio as pin

from jimi_description.params import LinkParams, RobotParams

FloatArray = NDArray[np.float64]

NQ = 5
IDX_X, IDX_Z, IDX_BODY, IDX_HIP, IDX_KNEE = range(NQ)
AXIS = np.array([0.0, -1.0, 0.0])  # thesis z (out of the page) = world -y


def _planar_inertia(link: LinkParams, com_z: float) -> pin.Inertia:
    """Spatial inertia of a link whose CoM is at local (0, 0, com_z); planar I about y."""
    rot_inertia = np.diag([link.inertia, link.inertia, link.inertia])
    return pin.Inertia(link.mass, np.array([0.0, 0.0, com_z]), rot_inertia)


@dataclass(frozen=True)
class JimiModel:
    """A built model: Pinocchio model plus frame ids (create one pin.Data per user)."""

    model: pin.Model
    params: RobotParams
    foot_frame: int
    knee_frame: int
    hip_frame: int
    body_com_frame: int

    def new_data(self) -> pin.Data:
        """A fresh workspace for this model."""
        return self.model.createData()


def build_model(params: RobotParams) -> JimiModel:
    """Build the planar Pinocchio model of JIMI from its description."""
    model = pin.Model()
    model.name = f'jimi_{params.name}'
    model.gravity = pin.Motion(np.array([0.0, 0.0, -params.plane_gravity, 0.0, 0.0, 0.0]))

    base = pin.JointModelComposite()
    base.addJoint(pin.JointModelPX())
    base.addJoint(pin.JointModelPZ())
    base.addJoint(pin.JointModelRevoluteUnaligned(AXIS))
    base_id = model.addJoint(0, base, pin.SE3.Identity(), 'base')
    # Body: the hip is its foot-side joint, its CoM a_b above the hip along the body axis.
    model.appendBodyToJoint(
        base_id, _planar_inertia(params.body, params.body.a), pin.SE3.Identity()
    )

    hip_id = model.addJoint(
        base_id, pin.JointModelRevoluteUnaligned(AXIS), pin.SE3.Identity(), 'hip'
    )
    # Thigh: hangs below the hip; its CoM is b_t below the hip, the knee a_t + b_t below.
    model.appendBodyToJoint(
        hip_id, _planar_inertia(params.thigh, -params.thigh.b), pin.SE3.Identity()
    )

    knee_placement = pin.SE3(np.eye(3), np.array([0.0, 0.0, -params.thigh.length]))
    knee_id = model.addJoint(hip_id, pin.JointModelRevoluteUnaligned(AXIS), knee_placement, 'knee')
    model.appendBodyToJoint(
        knee_id, _planar_inertia(params.shank, -params.shank.b), pin.SE3.Identity()
    )

    def add_frame(name: str, parent: int, z: float) -> int:
        placement = pin.SE3(np.eye(3), np.array([0.0, 0.0, z]))
        return int(model.addFrame(pin.Frame(name, parent, placement, pin.FrameType.OP_FRAME)))

    foot = add_frame('foot', knee_id, -params.shank.length)
    knee = add_frame('knee_frame', knee_id, 0.0)
    hip = add_frame('hip_frame', hip_id, 0.0)
    body_com = add_frame('body_com', base_id, params.body.a)
    add_frame('thigh_com', hip_id, -params.thigh.b)
    add_frame('shank_com', knee_id, -params.shank.b)
    add_frame('head', base_id, params.body.length)
    return JimiModel(model, params, foot, knee, hip, body_com)


def thesis_to_model(
    theta_s: float, theta_t: float, theta_b: float, x_f: float, z_f: float, params: RobotParams
) -> FloatArray:
    """Model configuration from the thesis' q = [theta_s, theta_t, theta_b, x_f, y_f]."""
    # The hip sits up the leg from the foot: along each link, +z local = (-sin th, cos th).
    ls, lt = params.shank.length, params.thigh.length
    x_h = x_f - ls * np.sin(theta_s) - lt * np.sin(theta_t)
    z_h = z_f + ls * np.cos(theta_s) + lt * np.cos(theta_t)
    return np.array([x_h, z_h, theta_b, theta_t - theta_b, theta_s - theta_t])


def model_to_thesis(q: FloatArray, params: RobotParams) -> FloatArray:
    """Thesis coordinates [theta_s, theta_t, theta_b, x_f, y_f] from a model configuration."""
    theta_b = q[IDX_BODY]
    theta_t = theta_b + q[IDX_HIP]
    theta_s = theta_t + q[IDX_KNEE]
    ls, lt = params.shank.length, params.thigh.length
    x_f = q[IDX_X] + ls * np.sin(theta_s) + lt * np.sin(theta_t)
    z_f = q[IDX_Z] - ls * np.cos(theta_s) - lt * np.cos(theta_t)
    return np.array([theta_s, theta_t, theta_b, x_f, z_f])


def thesis_velocity_map(params: RobotParams, q: FloatArray) -> FloatArray:
    """Jacobian d(thesis q)/d(model q), so that qdot_thesis = T @ v_model (5x5)."""
    th = model_to_thesis(q, params)
    theta_s, theta_t = th[0], th[1]
    ls, lt = params.shank.length, params.thigh.length
    T = np.zeros((NQ, NQ))
    T[0, IDX_BODY] = T[0, IDX_HIP] = T[0, IDX_KNEE] = 1.0  # theta_s = b + hip + knee
    T[1, IDX_BODY] = T[1, IDX_HIP] = 1.0  # theta_t = b + hip
    T[2, IDX_BODY] = 1.0
    dxs, dzs = ls * np.cos(theta_s), ls * np.sin(theta_s)
    dxt, dzt = lt * np.cos(theta_t), lt * np.sin(theta_t)
    T[3, IDX_X] = 1.0
    T[3] += dxs * T[0] + dxt * T[1]
    T[4, IDX_Z] = 1.0
    T[4] += dzs * T[0] + dzt * T[1]
    return T
