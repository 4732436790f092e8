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
- Latency: the base pose is propagated from its capture time to the output time with the
  filtered base velocity; joint angles are the newest available.
- Velocities: a constant-velocity Kalman filter per base coordinate (irregular dt from the
  stamps); joint rates from the joint velocities if given, else backward differences.
- CoM and centroidal momenta (5.6) from Pinocchio (computeCentroidalMomentum); virtual leg
  (5.4-5.5); contact: foot height and vertical foot speed below thresholds.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
import math

import numpy as np
from numpy.typing import NDArray
import pinocchio as pin

from jimi_description.model import (
    IDX_BODY,
    IDX_HIP,
    IDX_KNEE,
    JimiModel,
    build_model,
    model_to_thesis,
    thesis_velocity_map,
)
from jimi_description.params import RobotParams
from jimi_estimator.errors import MeasurementError, check_range
from jimi_estimator.finite_diff import BackwardDifferentiator

FloatArray = NDArray[np.float64]
BODIES = ('body', 'thigh', 'shank')
_FRAMES = {'body': 'body_com', 'thigh': 'thigh_com', 'shank': 'shank_com'}
_HISTORY = 0.2  # joint angle history kept for latency matching [s]

STATUS_OK = 0
STATUS_POSE_STALE = 1
STATUS_JOINTS_STALE = 2
STATUS_BODY_SWITCHED = 4
CONTACT_UNKNOWN, CONTACT_FLIGHT, CONTACT_STANCE = 0, 1, 2


@dataclass(frozen=True)
class StateConfig:
    """Tuning of the robot state estimator (validated)."""

    pose_timeout: float = 0.03  # a body pose older than this is stale [s]
    joints_timeout: float = 0.02  # joint angles older than this are stale [s]
    switch_time_constant: float = 0.1  # decay of the switch offset [s]
    position_std: float = 5e-4  # Vicon position noise [m]
    angle_std: float = 2e-3  # Vicon angle noise [rad]
    accel_std: float = 2.0  # white-acceleration process noise of the base [m/s^2, rad/s^2]
    contact_height: float = 0.01  # foot height below which contact is possible [m]
    contact_speed: float = 0.3  # vertical foot speed below which contact is declared [m/s]

    def __post_init__(self) -> None:
        """Validate."""
        check_range('pose_timeout', self.pose_timeout, 1e-4, 10.0)
        check_range('joints_timeout', self.joints_timeout, 1e-4, 10.0)
        check_range('switch_time_constant', self.switch_time_constant, 1e-4, 10.0)
        check_range('position_std', self.position_std, 1e-7, 1.0)
        check_range('angle_std', self.angle_std, 1e-7, 1.0)
        check_range('accel_std', self.accel_std, 1e-3, 1e5)
        check_range('contact_height', self.contact_height, 0.0, 1.0)
        check_range('contact_speed', self.contact_speed, 0.0, 100.0)


@dataclass(frozen=True)
class Pose:
    """One Vicon body pose (world), reduced to the sagittal plane."""

    body: str
    t: float  # capture time [s]
    x: float  # CoM position, world x [m]
    z: float  # CoM position, world z [m]
    theta: float  # link angle, thesis convention [rad]


def pose_from_quaternion(body: str, t: float, position: FloatArray, quat_xyzw: FloatArray) -> Pose:
    """Pose from a world position and an orientation quaternion (x, y, z, w).

    The link's local z axis in world is (-sin theta, 0, cos theta) (rotation about -y).
    """
    if body not in BODIES:
        raise MeasurementError(f'unknown Vicon body {body!r}; allowed {list(BODIES)}')
    values = np.concatenate([np.asarray(position, float), np.asarray(quat_xyzw, float)])
    if not np.all(np.isfinite(values)) or not math.isfinite(t):
        raise MeasurementError(f'non-finite pose of {body!r}')
    norm = float(np.linalg.norm(quat_xyzw))
    if norm < 0.5:  # the Tracker sends zeros for an occluded body
        raise MeasurementError(f'{body!r}: invalid (occluded) orientation')
    R = pin.Quaternion(*(np.asarray(quat_xyzw, float) / norm)).toRotationMatrix()
    theta = math.atan2(-R[0, 2], R[2, 2])
    return Pose(body, float(t), float(position[0]), float(position[2]), theta)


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


class _CvFilter:
    """Constant-velocity Kalman filter on one coordinate (position + rate), irregular dt."""

    def __init__(self, meas_std: float, accel_std: float):
        self.r = meas_std**2
        self.q = accel_std**2
        self.x = np.zeros(2)
        self.P = np.diag([1.0, 100.0])
        self.t: float | None = None

    def predict_to(self, t: float) -> FloatArray:
        """State propagated to t without changing the filter [pos, rate]."""
        if self.t is None:
            return self.x.copy()
        dt = t - self.t
        return np.array([self.x[0] + dt * self.x[1], self.x[1]])

    def update(self, t: float, z: float) -> None:
        if self.t is None:
            self.x = np.array([z, 0.0])
            self.t = t
            return
        dt = t - self.t
        if dt <= 0:
            return
        F = np.array([[1.0, dt], [0.0, 1.0]])
        Q = self.q * np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]])
        self.x = F @ self.x
        self.P = F @ self.P @ F.T + Q
        s = self.P[0, 0] + self.r
        k = self.P[:, 0] / s
        self.x = self.x + k * (z - self.x[0])
        i_kh = np.eye(2) - np.outer(k, [1.0, 0.0])
        self.P = i_kh @ self.P @ i_kh.T + self.r * np.outer(k, k)  # Joseph form
        self.t = t

    def shift(self, offset: float) -> None:
        self.x[0] += offset


class RobotStateEstimator:
    """Fuses Vicon body poses and joint angles into the planar robot state."""

    def __init__(self, params: RobotParams, config: StateConfig | None = None):
        """Build the Pinocchio model once; one data workspace for this estimator."""
        self.params = params
        self.config = config or StateConfig()
        self.jimi: JimiModel = build_model(params)
        self.model = self.jimi.model
        self.data = self.model.createData()
        self.frames = {b: self.model.getFrameId(f) for b, f in _FRAMES.items()}
        c = self.config
        self._base = [
            _CvFilter(c.position_std, c.accel_std),
            _CvFilter(c.position_std, c.accel_std),
            _CvFilter(c.angle_std, c.accel_std),
        ]
        self._joints: FloatArray | None = None  # [hip, knee] [rad]
        self._joint_rates: FloatArray | None = None
        self._joints_t: float | None = None
        self._joint_fd = BackwardDifferentiator(1, 2)
        self._history: deque[tuple[float, FloatArray]] = deque()
        self._latest: dict[str, Pose] = {}
        self.source: str = ''
        self._offset = np.zeros(3)
        self._offset_t = 0.0
        self._switched = False
        self.rejected = 0
        self.switches = 0

    # --- inputs -------------------------------------------------------------------------
    def add_joints(
        self, t: float, hip: float, knee: float, rates: FloatArray | None = None
    ) -> None:
        """Joint angles [rad] (and rates [rad/s] if measured) at time t [s]."""
        values = [t, hip, knee] + ([] if rates is None else list(rates))
        if not all(math.isfinite(float(v)) for v in values):
            self.rejected += 1
            raise MeasurementError('non-finite joint angles')
        if self._joints_t is not None and t < self._joints_t:
            self.rejected += 1
            raise MeasurementError(f'joint stamp {t} before {self._joints_t}')
        angles = np.array([hip, knee], dtype=float)
        if rates is not None:
            self._joint_rates = np.asarray(rates, dtype=float)
        elif self._joints_t is None or t > self._joints_t:
            fd = self._joint_fd.push(t, angles)
            self._joint_rates = np.zeros(2) if fd is None else np.asarray(fd, float)
        self._joints = angles
        self._joints_t = t
        self._history.append((t, angles))
        while self._history and t - self._history[0][0] > _HISTORY:
            self._history.popleft()

    def joints_at(self, t: float) -> FloatArray:
        """Joint angles interpolated at t (a pose's capture time) from the recent history."""
        assert self._joints is not None
        hist = self._history
        if len(hist) < 2 or t >= hist[-1][0]:
            return self._joints
        times = np.fromiter((h[0] for h in hist), dtype=float, count=len(hist))
        values = np.array([h[1] for h in hist])
        return np.array([np.interp(t, times, values[:, j]) for j in range(2)])

    def _base_from_pose(self, pose: Pose, joints: FloatArray) -> FloatArray:
        """[x_h, z_h, theta_b] that puts the body's CoM frame at the measured pose."""
        hip, knee = float(joints[0]), float(joints[1])
        theta_b = {'body': pose.theta, 'thigh': pose.theta - hip}.get(
            pose.body, pose.theta - hip - knee
        )
        q = np.zeros(self.model.nq)
        q[IDX_BODY], q[IDX_HIP], q[IDX_KNEE] = theta_b, hip, knee
        pin.framesForwardKinematics(self.model, self.data, q)
        p = self.data.oMf[self.frames[pose.body]].translation
        return np.array([pose.x - p[0], pose.z - p[2], theta_b])

    def add_pose(self, pose: Pose) -> None:
        """A Vicon body pose (needs joint angles first; else it is only remembered)."""
        last = self._latest.get(pose.body)
        if last is not None and pose.t <= last.t:
            self.rejected += 1
            raise MeasurementError(f'{pose.body}: pose stamp {pose.t} not after {last.t}')
        self._latest[pose.body] = pose
        if self._joints is None:
            return
        wanted = self._choose(pose.t)
        if wanted != pose.body:
            return
        base = self._base_from_pose(pose, self.joints_at(pose.t))
        if self._base[2].t is not None:
            # atan2 wraps at +-pi; the body angle is continuous (a tumbling robot passes pi)
            ref = float(self._base[2].predict_to(pose.t)[0])
            base[2] = ref + math.remainder(float(base[2]) - ref, 2.0 * math.pi)
        if self.source and self.source != pose.body:
            # Re-reference the filters to the new source and keep the old output as a
            # decaying offset, so the published state does not jump.
            filtered = np.array([f.predict_to(pose.t)[0] for f in self._base])
            output = filtered + self._decay(pose.t)
            for f, jump in zip(self._base, base - filtered, strict=True):
                f.shift(float(jump))
            self._offset = output - base
            self._offset_t = pose.t
            self._switched = True
            self.switches += 1
        elif not self.source:
            self._offset = np.zeros(3)
        self.source = pose.body
        for f, z in zip(self._base, base, strict=True):
            f.update(pose.t, float(z))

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
        if self._joints is None or self._base[0].t is None:
            return None
        flags = STATUS_OK
        pose_t = self._base[0].t
        assert pose_t is not None and self._joints_t is not None
        pose_age = t - pose_t
        if pose_age > self.config.pose_timeout:
            flags |= STATUS_POSE_STALE
        if t - self._joints_t > self.config.joints_timeout:
            flags |= STATUS_JOINTS_STALE
        if self._switched:
            flags |= STATUS_BODY_SWITCHED
            self._switched = False
        pred = np.array([f.predict_to(t) for f in self._base])  # rows: [pos, rate]
        q = np.zeros(self.model.nq)
        q[:3] = pred[:, 0] + self._decay(t)
        q[IDX_HIP], q[IDX_KNEE] = self._joints
        v = np.zeros(self.model.nv)
        v[:3] = pred[:, 1]
        if self._joint_rates is not None:
            v[IDX_HIP], v[IDX_KNEE] = self._joint_rates
        return self._derived(t, q, v, flags, pose_age)

    def _derived(
        self, t: float, q: FloatArray, v: FloatArray, flags: int, pose_age: float
    ) -> RobotStateEstimate:
        model, data = self.model, self.data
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
        c = self.config
        contact = (
            CONTACT_STANCE
            if foot[2] <= c.contact_height and abs(foot_v[2]) <= c.contact_speed
            else CONTACT_FLIGHT
        )
        if flags & STATUS_POSE_STALE:
            contact = CONTACT_UNKNOWN
        return RobotStateEstimate(
            t=t,
            q=q,
            v=v,
            thesis_q=model_to_thesis(q, self.params),
            thesis_v=thesis_velocity_map(self.params, q) @ v,
            total_mass=mass,
            com=com,
            com_rate=com_rate,
            p_c=np.array([hg.linear[0], hg.linear[2]]),
            l_c=float(-hg.angular[1]),  # thesis CCW = about world -y
            leg_angle=angle,
            leg_length=length,
            leg_angle_rate=angle_rate,
            leg_length_rate=length_rate,
            contact=contact,
            source_body=self.source,
            pose_age=pose_age,
            status_flags=flags,
        )
