"""The robot state estimator's output: RobotStateEstimate and what it derives from q, v.

CoM and centroidal momenta (5.6) from Pinocchio (computeCentroidalMomentum); virtual leg
(5.4-5.5), the foot minus the CoM; the contact flag of ContactDetector and grf_x, grf_z: the
torque-implied contact force in stance (0 in flight, NaN without torques). backend 'compiled'
reads the same quantities from one jimi_description.planar evaluation.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math

import numpy as np
from numpy.typing import NDArray
import pinocchio as pin

from jimi_description import planar
from jimi_description.model import (
    IDX_BODY,
    IDX_HIP,
    IDX_KNEE,
    model_to_thesis,
    thesis_velocity_map,
)
from jimi_estimator.contact import ContactDetector
from jimi_estimator.state_kinematics import StateKinematics

FloatArray = NDArray[np.float64]
STATUS_OK = 0  # the status flags of jimi_msgs/RobotState
STATUS_POSE_STALE = 1
STATUS_JOINTS_STALE = 2
STATUS_BODY_SWITCHED = 4


@dataclass
class RobotStateEstimate:
    """Everything jimi_msgs/RobotState carries (model q, v and derived quantities)."""

    t: float
    q: FloatArray
    v: FloatArray
    thesis_q: FloatArray  # [theta_s, theta_t, theta_b, x_f, z_f]
    thesis_v: FloatArray
    total_mass: float
    com: FloatArray  # (x, z) [m]
    com_rate: FloatArray  # [m/s]
    p_c: FloatArray  # (p_cx, p_cz) [kg m/s]
    l_c: float  # [kg m^2/s], thesis CCW positive
    leg_angle: float
    leg_length: float
    leg_angle_rate: float
    leg_length_rate: float
    contact: int
    source_body: str
    pose_age: float
    status_flags: int
    grf: FloatArray = field(default_factory=lambda: np.full(2, np.nan))  # (x, z) [N]


class DerivedQuantities:
    """RobotStateEstimate of a state (q, v) with the backend's rigid-body evaluation."""

    def __init__(self, kinematics: StateKinematics):
        """The model, workspace and backend of the estimator's kinematics."""
        self.params = kinematics.params
        self.jimi = kinematics.jimi
        self.data = kinematics.data
        self.planar = kinematics.planar
        self.compiled = kinematics.compiled

    def estimate(
        self,
        t: float,
        q: FloatArray,
        v: FloatArray,
        flags: int,
        pose_age: float,
        source: str,
        contact: ContactDetector,
    ) -> RobotStateEstimate:
        """The estimate at t [s] of q, v (model), with its status flags and pose age [s]."""
        if self.compiled:  # one jimi_description.planar evaluation (same quantities)
            out = self.planar.evaluate(q, v)
            mass = self.planar.mass
            A_g = planar.block(out, planar.O_A_G, 3, 5)
            p_c = A_g[:2] @ v
            com = out[planar.O_COM : planar.O_COM + 2].copy()
            com_rate = p_c / mass
            fx, fz = float(out[planar.O_FOOT]), float(out[planar.O_FOOT + 1])
            fvx, fvz = float(out[planar.O_FOOT_VEL]), float(out[planar.O_FOOT_VEL + 1])
            dx, dz = fx - float(com[0]), fz - float(com[1])
            ddx, ddz = fvx - float(com_rate[0]), fvz - float(com_rate[1])
            length = math.hypot(dx, dz)
            angle = math.atan2(dx, -dz)
            length_rate = (dx * ddx + dz * ddz) / length if length > 0 else 0.0
            angle_rate = (-dz * ddx + dx * ddz) / length**2 if length > 0 else 0.0
            theta_b = float(q[IDX_BODY])
            theta_t = theta_b + float(q[IDX_HIP])
            w_b = float(v[IDX_BODY])
            w_t = w_b + float(v[IDX_HIP])
            # thesis q = [theta_s, theta_t, theta_b, x_f, z_f]: the link angles and the foot
            thesis_q = np.array([theta_t + float(q[IDX_KNEE]), theta_t, theta_b, fx, fz])
            thesis_v = np.array([w_t + float(v[IDX_KNEE]), w_t, w_b, fvx, fvz])
            l_c = float(out[planar.O_L_C])
        else:
            model, data = self.jimi.model, self.data
            pin.computeCentroidalMomentum(model, data, q, v)
            hg = data.hg
            mass = float(pin.computeTotalMass(model))
            com = np.array([data.com[0][0], data.com[0][2]])
            com_rate = np.array([hg.linear[0], hg.linear[2]]) / mass
            pin.forwardKinematics(model, data, q, v)
            pin.updateFramePlacements(model, data)
            foot = data.oMf[self.jimi.foot_frame].translation
            foot_v = pin.getFrameVelocity(
                model, data, self.jimi.foot_frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
            ).linear
            d = np.array([foot[0] - com[0], foot[2] - com[1]])
            dd = np.array([foot_v[0] - com_rate[0], foot_v[2] - com_rate[1]])
            length = float(np.hypot(*d))
            angle = math.atan2(d[0], -d[1])
            length_rate = float(d @ dd) / length if length > 0 else 0.0
            angle_rate = float(-d[1] * dd[0] + d[0] * dd[1]) / length**2 if length > 0 else 0.0
            fz, fvz = float(foot[2]), float(foot_v[2])
            thesis_q = model_to_thesis(q, self.params)
            thesis_v = thesis_velocity_map(self.params, q) @ v
            p_c = np.array([hg.linear[0], hg.linear[2]])
            l_c = float(-hg.angular[1])  # thesis CCW = about world -y
        flag, grf = contact.output(fz, fvz, flags & STATUS_POSE_STALE)
        return RobotStateEstimate(
            t=t,
            q=q,
            v=v,
            thesis_q=thesis_q,
            thesis_v=thesis_v,
            total_mass=mass,
            com=com,
            com_rate=com_rate,
            p_c=p_c,
            l_c=l_c,
            leg_angle=angle,
            leg_length=length,
            leg_angle_rate=angle_rate,
            leg_length_rate=length_rate,
            contact=flag,
            source_body=source,
            pose_age=pose_age,
            status_flags=flags,
            grf=grf,
        )
