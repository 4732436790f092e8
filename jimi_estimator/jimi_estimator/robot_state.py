"""Planar robot state from whichever Vicon body is visible plus the joint angles (thesis 8.1).

Conventions: jimi_description.model (q = [x_h, z_h, theta_b, hip, knee], v its rate) and
jimi_msgs/RobotState. A Vicon body pose is the pose of the link's CoM frame in `world`
('body_com', 'thigh_com', 'shank_com'; local z along the link towards the head), stamped with
its capture time.

- Base from one body: with the joint angles, the link angle gives theta_b, and the difference
  between the measured CoM position and the model's (for the base at the origin) gives the hip
  position. Preference body > thigh > shank (fewest joints in the chain); the source only
  changes when the current one is stale (occlusion).
- No jumps on a switch: the difference between the old source's prediction and the new
  source's value is kept as an offset that decays with `switch_time_constant`.
- Base velocity: base_model 'momentum' (default) steps an EKF on the base pose and the
  centroidal momentum at every joint sample (momentum_ekf; in stance the foot's zero velocity
  is a pseudo-measurement); 'kinematic' a constant-velocity filter per base coordinate.
- Latency: a pose captured at t_c updates the current state with the innovation against the
  filter's own trajectory at t_c (current pose minus the displacement predicted since t_c);
  the output is extrapolated from the newest joint sample to the output time.
- A pose captured after the newest joint sample waits for the joints (under load DDS can
  deliver joint_states later than Vicon).
- backend 'compiled' (default) evaluates the rigid-body quantities with jimi_description.planar
  and the EKF steps with momentum_kernels (numba); 'pinocchio' is the numpy/Pinocchio
  reference, equal to it to round-off (test_estimator_robot_state_compiled.py).

Its parts: robot_state_config (StateConfig), pose, joint_buffer, momentum_ekf, contact (the
stance / flight decision), state_kinematics (rigid-body evaluations), derived_quantities (the
output, RobotStateEstimate). This module re-exports their public names.
"""

from __future__ import annotations

from collections import deque
import math

import numpy as np
from numpy.typing import NDArray
import pinocchio as pin

from jimi_description import planar
from jimi_description.model import IDX_HIP, IDX_KNEE, model_to_thesis
from jimi_description.params import RobotParams
from jimi_estimator import momentum_kernels as mk
from jimi_estimator.contact import (
    CONTACT_FLIGHT,
    CONTACT_STANCE,
    CONTACT_UNKNOWN,
    ContactDetector,
)
from jimi_estimator.cv_filters import CvFilter
from jimi_estimator.derived_quantities import (
    STATUS_BODY_SWITCHED,
    STATUS_JOINTS_STALE,
    STATUS_OK,
    STATUS_POSE_STALE,
    DerivedQuantities,
    RobotStateEstimate,
)
from jimi_estimator.errors import MeasurementError
from jimi_estimator.joint_buffer import JointBuffer
from jimi_estimator.momentum_ekf import NO_FOOT, NX, MomentumEkf
from jimi_estimator.pose import BODIES, Pose, pose_from_quaternion
from jimi_estimator.robot_state_config import BACKENDS, MAX_GAP, StateConfig
from jimi_estimator.state_kinematics import StateKinematics

__all__ = [
    'BACKENDS',
    'BODIES',
    'CONTACT_FLIGHT',
    'CONTACT_STANCE',
    'CONTACT_UNKNOWN',
    'STATUS_BODY_SWITCHED',
    'STATUS_JOINTS_STALE',
    'STATUS_OK',
    'STATUS_POSE_STALE',
    'Pose',
    'RobotStateEstimate',
    'RobotStateEstimator',
    'StateConfig',
    'pose_from_quaternion',
]

FloatArray = NDArray[np.float64]
_MAX_EARLY = 64  # poses kept that were captured after the newest joint sample
_START_SPAN = 0.01  # poses this far apart give the starting base velocity [s]


class RobotStateEstimator:
    """Fuses Vicon body poses and joint angles into the planar robot state."""

    def __init__(self, params: RobotParams, config: StateConfig | None = None):
        """Build the Pinocchio model once; one data workspace for this estimator."""
        self.params = params
        self.config = config or StateConfig()
        c = self.config
        self.compiled = c.backend == 'compiled'
        kin = self._kinematics = StateKinematics(params, self.compiled)
        self.jimi = kin.jimi
        self.model, self.data, self.frames = kin.model, kin.data, kin.frames
        self._planar = kin.planar
        self._kin_planar = np.empty(planar.N_OUT)
        self._Ab_inv = np.empty((3, 3))
        self._kin = np.empty(mk.N_K)
        stds = (c.position_std, c.position_std, c.angle_std)  # x_h, z_h, theta_b
        self._base = [CvFilter(std, c.accel_std) for std in stds]
        self._joints = JointBuffer(params, c)
        self._efforts: FloatArray | None = None  # measured joint torques [N m]
        self._latest: dict[str, Pose] = {}
        self.source: str = ''
        self._offset = np.zeros(3)
        self._offset_t = 0.0
        self._switched = False
        self.rejected = 0
        self.switches = 0
        self.momentum = c.base_model == 'momentum'
        self._ekf = MomentumEkf(c)
        self._contact = ContactDetector(c)
        self._derive = DerivedQuantities(self._kinematics)
        self._pose_t: float | None = None  # capture time of the newest pose used [s]
        self._vicon_foot_z = math.inf  # foot height of the newest pose alone [m]
        self._early: deque[Pose] = deque()  # poses waiting for the joints to catch up
        self._first: tuple[str, float, FloatArray] | None = None  # (body, t, base) at start
        self._Ag: FloatArray | None = None  # centroidal map rows of the last joint sample
        self.mass = float(pin.computeTotalMass(self.model))
        self._pose_H = np.zeros((3, NX))  # a pose measures the base pose
        self._pose_H[:, :3] = np.eye(3)
        self._pose_R = np.diag([c.position_std**2, c.position_std**2, c.angle_std**2])
        self.gravity = float(-self.model.gravity.linear[2])

    # --- inputs -------------------------------------------------------------------------
    def add_joints(
        self,
        t: float,
        hip: float,
        knee: float,
        rates: FloatArray | None = None,
        efforts: FloatArray | None = None,
    ) -> None:
        """Joint angles [rad] (rates [rad/s], torques [N m] if measured) at time t [s]."""
        # (sums: a NaN or inf in any term makes the sum non-finite; scalar math at 1 kHz)
        if efforts is not None and not math.isfinite(float(efforts[0]) + float(efforts[1])):
            efforts = None  # a torque reading is optional evidence: drop it, keep the angles
        finite = t + hip + knee + (0.0 if rates is None else float(rates[0]) + float(rates[1]))
        if not math.isfinite(finite):
            self.rejected += 1
            raise MeasurementError('non-finite joint angles')
        joints_t = self._joints.t
        if joints_t is not None and t < joints_t:
            self.rejected += 1
            raise MeasurementError(f'joint stamp {t} before {joints_t}')
        self._joints.push(t, hip, knee, rates)
        self._efforts = None if efforts is None else np.asarray(efforts, dtype=float)
        if self.momentum and self._ekf.t is not None:
            if t - self._ekf.t > MAX_GAP:
                self._ekf.t = None  # joints were silent: restart from the next pose
            else:
                self._step(t)
        while self._early and self._early[0].t <= t:
            self._fuse_pose(self._early.popleft())

    # --- momentum EKF -------------------------------------------------------------------
    def _q_now(self) -> FloatArray:
        angles = self._joints.angles
        assert angles is not None
        q = np.zeros(self.model.nq)
        q[:3] = self._ekf.x[:3]
        q[IDX_HIP], q[IDX_KNEE] = angles
        return q

    def _step(self, t: float) -> None:
        """Contact decision, then EKF prediction to the joint sample t and stance constraint."""
        if self.compiled:
            self._step_compiled(t)
            return
        ekf, c, contact = self._ekf, self.config, self._contact
        q, vj = self._q_now(), self._joints.velocity()
        Ag, com, foot, J = self._kinematics.at(q)
        Ab_inv = np.linalg.inv(Ag[:, :3])
        vb = Ab_inv @ (ekf.x[3:6] - Ag[:, 3:] @ vj)
        foot_vz = float(J[1, :3] @ vb + J[1, 3:] @ vj)
        self._Ag = Ag  # for the output (depends on theta_b and the joints only)
        near = contact.stance or float(foot[1]) <= self.config.contact_height
        # the contact force only matters at the ground: skip its dynamics in flight (CPU)
        contact.grf = (
            self._kinematics.contact_force(q, np.concatenate([vb, vj]), J, self._efforts)
            if near
            else np.where(self._efforts is None, np.nan, np.zeros(2))
        )
        if contact.update(t, float(foot[1]), foot_vz, self._vicon_foot_z, self._pose_t):
            ekf.impulse(foot - com)  # touchdown
        r = foot - com
        ekf.predict(t, vb, self.mass * self.gravity, Ab_inv, r if contact.stance else None)
        if contact.stance:
            # rigid no-slip contact: the foot does not move (3.34)
            Hh = J[:, :3] @ Ab_inv
            foot_v = Hh @ (ekf.x[3:6] - Ag[:, 3:] @ vj) + J[:, 3:] @ vj
            H = np.zeros((2, NX))
            H[:, 3:6] = Hh
            ekf.update(H, -foot_v, np.eye(2) * c.foot_speed_std**2)

    def _step_compiled(self, t: float) -> None:
        """`_step` with momentum_kernels and jimi_description.planar (same equations)."""
        ekf, c, contact = self._ekf, self.config, self._contact
        q, vj = self._q_now(), self._joints.velocity()
        efforts = self._efforts
        # a buffer of its own: its A_g and J are used until the next joint sample
        kin, out, Ab_inv = self._kin, self._kin_planar, self._Ab_inv
        mk.kinematics(
            q, vj, ekf.x[3:6], NO_FOOT if efforts is None else efforts, efforts is not None,
            contact.stance, c.contact_height, self._planar.P, out, Ab_inv, kin,
        )  # fmt: skip
        A_g = planar.block(out, planar.O_A_G, 3, 5)
        self._Ag = A_g
        foot = kin[mk.K_FOOT : mk.K_FOOT + 2]
        com = kin[mk.K_COM : mk.K_COM + 2]
        contact.grf = kin[mk.K_GRF : mk.K_GRF + 2].copy()
        foot_vz = float(kin[mk.K_FOOT_VZ])
        if contact.update(t, float(foot[1]), foot_vz, self._vicon_foot_z, self._pose_t):
            ekf.impulse(foot - com)  # touchdown
        vb = kin[mk.K_VB : mk.K_VB + 3]
        J = planar.block(out, planar.O_J_FOOT, 2, 5)
        stance = contact.stance
        ekf.predict(t, vb, self.mass * self.gravity, Ab_inv, foot - com if stance else None)
        if stance:
            mk.stance_update(ekf.x, ekf.P, J, Ab_inv, A_g, vj, c.foot_speed_std**2)

    def joints_at(self, t: float) -> FloatArray:
        """Joint angles interpolated at t (a pose's capture time) from the recent history."""
        return self._joints.at(t)

    def add_pose(self, pose: Pose) -> None:
        """A Vicon body pose (needs joint angles first; else it is only remembered)."""
        last = self._latest.get(pose.body)
        if last is not None and pose.t <= last.t:
            self.rejected += 1
            raise MeasurementError(f'{pose.body}: pose stamp {pose.t} not after {last.t}')
        self._latest[pose.body] = pose
        joints_t = self._joints.t
        if joints_t is None:
            return
        if self.momentum and self._ekf.t is not None and pose.t > joints_t:
            # Captured after the newest joint sample (joints delayed more than Vicon): fuse it
            # when the joints reach its capture time, else its base uses stale joint angles.
            self._early.append(pose)
            while len(self._early) > _MAX_EARLY:
                self._early.popleft()
            return
        self._fuse_pose(pose)

    def _fuse_pose(self, pose: Pose) -> None:
        wanted = self._choose(pose.t)
        if wanted != pose.body:
            return
        base = self._kinematics.base_from_pose(pose, self.joints_at(pose.t))
        if self.momentum and self._ekf.t is None:
            self._start(pose, base, np.zeros(3))  # at rest; the velocity follows below
            self._first = (pose.body, pose.t, base)
            return
        first = self._first
        if self.momentum and first is not None and first[0] == pose.body:
            if pose.t - first[1] >= _START_SPAN:
                # Re-start the momentum from the base velocity of two poses: a start "at
                # rest" while the robot falls converges slowly (the momentum model is stiff).
                d = base - first[2]
                d[2] = math.remainder(float(d[2]), 2.0 * math.pi)
                self._start(pose, base, d / (pose.t - first[1]))
                self._first = None
                return
        if self._started():
            # atan2 wraps at +-pi; the body angle is continuous (a tumbling robot passes pi)
            ref = float(self._filtered_at(pose.t)[2])
            base[2] = ref + math.remainder(float(base[2]) - ref, 2.0 * math.pi)
        if self.source and self.source != pose.body:
            # Re-reference the filters to the new source and keep the old output as a
            # decaying offset, so the published state does not jump.
            filtered = self._filtered_at(pose.t)
            output = filtered + self._decay(pose.t)
            self._shift(base - filtered)
            self._offset = output - base
            self._offset_t = pose.t
            self._switched = True
            self.switches += 1
        elif not self.source:
            self._offset = np.zeros(3)
        self.source = pose.body
        self._pose_t = pose.t
        q = np.zeros(self.model.nq)
        q[:3] = base + self._decay(pose.t)
        q[IDX_HIP], q[IDX_KNEE] = self.joints_at(pose.t)
        self._vicon_foot_z = float(model_to_thesis(q, self.params)[4])
        if not self.momentum:
            for f, z in zip(self._base, base, strict=True):
                f.update(pose.t, float(z))
            return
        # latency: innovation against the filter's trajectory at the capture time
        self._ekf.update(self._pose_H, base - self._filtered_at(pose.t), self._pose_R)

    def _start(self, pose: Pose, base: FloatArray, vb: FloatArray) -> None:
        """Start the momentum EKF at the newest joint sample with base velocity vb."""
        joints = self._joints
        assert joints.t is not None and joints.angles is not None
        q = np.zeros(self.model.nq)
        q[:3] = base
        q[IDX_HIP], q[IDX_KNEE] = joints.angles
        Ag = self._kinematics.at(q).A_g
        self._ekf.start(joints.t, base, Ag @ np.concatenate([vb, joints.velocity()]))
        # Starting (or restarting) with the foot at the ground: stance, so the foot constraint
        # gives the base velocity at once (the start assumes the base at rest).
        foot_z = float(model_to_thesis(q, self.params)[4])
        self._contact.restart(joints.t, foot_z <= self.config.liftoff_height)
        self.source = pose.body
        self._pose_t = pose.t
        self._offset = np.zeros(3)

    def _started(self) -> bool:
        return self._ekf.t is not None if self.momentum else self._base[2].t is not None

    def _filtered_at(self, t: float) -> FloatArray:
        """The filter's base pose at t (t at most the latency back) [m, m, rad]."""
        if self.momentum:
            return self._ekf.x[:3] - self._ekf.displacement_since(t)
        return np.array([f.predict_to(t)[0] for f in self._base])

    def _shift(self, jump: FloatArray) -> None:
        if self.momentum:
            self._ekf.x[:3] += jump
        else:
            for f, d in zip(self._base, jump, strict=True):
                f.shift(float(d))

    def _choose(self, t: float) -> str:
        fresh = [
            b
            for b in BODIES
            if b in self._latest and t - self._latest[b].t <= self.config.pose_timeout
        ]
        if self.source in fresh:
            return self.source
        return fresh[0] if fresh else self.source

    def _decay(self, t: float) -> FloatArray:
        return self._offset * math.exp(
            -max(t - self._offset_t, 0.0) / self.config.switch_time_constant
        )

    # --- output -------------------------------------------------------------------------
    def estimate(self, t: float) -> RobotStateEstimate | None:
        """The state at time t [s] (latency-compensated), None before the first full set."""
        joints = self._joints
        if joints.angles is None or not self._started():
            return None
        flags = STATUS_OK
        pose_t = self._pose_t if self.momentum else self._base[0].t
        assert pose_t is not None and joints.t is not None
        pose_age = t - pose_t
        if pose_age > self.config.pose_timeout:
            flags |= STATUS_POSE_STALE
        if t - joints.t > self.config.joints_timeout:
            flags |= STATUS_JOINTS_STALE
        if self._switched:
            flags |= STATUS_BODY_SWITCHED
            self._switched = False
        q = np.zeros(self.model.nq)
        v = np.zeros(self.model.nv)
        q[IDX_HIP], q[IDX_KNEE] = joints.angles
        v[IDX_HIP], v[IDX_KNEE] = joints.velocity()
        if self.momentum:
            ekf = self._ekf
            assert ekf.t is not None
            q[:3] = ekf.x[:3]
            Ag = self._Ag if self._Ag is not None else self._kinematics.at(q).A_g
            if self.compiled:
                vb = np.empty(3)
                mk.base_velocity(Ag, ekf.x[3:6], v[3:], vb)
            else:
                vb = np.linalg.solve(Ag[:, :3], ekf.x[3:6] - Ag[:, 3:] @ v[3:])
            # from the newest joint sample to the output time (DDS delivers it 1-3 ms late);
            # the joint angles too, with their measured rates, within the staleness limit
            ahead = min(max(t - ekf.t, 0.0), self.config.joints_timeout)
            q[:3] += ahead * vb + self._decay(t)
            q[3:] += ahead * v[3:]
            v[:3] = vb
        else:
            pred = np.array([f.predict_to(t) for f in self._base])  # rows: [pos, rate]
            q[:3] = pred[:, 0] + self._decay(t)
            v[:3] = pred[:, 1]
        return self._derived(t, q, v, flags, pose_age)

    def _derived(
        self, t: float, q: FloatArray, v: FloatArray, flags: int, pose_age: float
    ) -> RobotStateEstimate:
        """The estimate of the state q, v at t (derived quantities, contact)."""
        return self._derive.estimate(t, q, v, flags, pose_age, self.source, self._contact)
