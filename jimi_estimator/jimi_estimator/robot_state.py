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
- Base velocity (base_model = 'momentum', default): an EKF on the base pose and the
  centroidal momentum h = (p_x, p_z, L_y) (5.6), stepped at every joint sample. The base
  velocity is not a state: v_b = A_b^-1 (h - A_j v_j) (A_g the centroidal map), so the
  reaction of the body to the leg's swing comes from the measured joint rates and not from
  differenced Vicon noise. Flight: h only changes by gravity (ballistic, L_y constant).
  Stance (rigid no-slip contact, 3.34): the unknown ground force is process noise acting on
  h through the foot (so the angular momentum about the foot stays consistent), the foot's
  zero velocity is a pseudo-measurement, and a touchdown inflates P by an impulse through
  the foot (impact map 3.43 conserves the angular momentum about the foot).
  base_model = 'kinematic': the former constant-velocity filter per base coordinate.
- Latency: a pose captured at t_c updates the current state with the innovation against the
  filter's own trajectory at t_c (current pose minus the displacement predicted since t_c);
  the output is extrapolated from the newest joint sample to the output time.
- Contact: touchdown when the filter's foot is at the ground (height below contact_height)
  and comes down faster than touchdown_speed, or rests there (not rising faster than
  contact_speed) with a positive contact force; lift-off, once the rigid-contact force that
  the measured joint torques (joint_states effort) imply has carried the robot (above
  contact_force), when it drops below liftoff_force, or when a Vicon pose captured in this
  stance alone puts the foot above liftoff_height. Each change needs contact_samples
  consecutive joint samples (debounce), and a touchdown min_flight after the lift-off unless
  the foot is below -liftoff_height.
- A pose captured after the newest joint sample waits for the joints (under load DDS can
  deliver joint_states later than Vicon).
- CoM and centroidal momenta (5.6) from Pinocchio (computeCentroidalMomentum); virtual leg
  (5.4-5.5); grf_x, grf_z: that contact force in stance (0 in flight, NaN without torques).
- backend 'compiled' (default) evaluates the rigid-body quantities with jimi_description.planar
  and the EKF steps with momentum_kernels (numba); 'pinocchio' is the numpy/Pinocchio
  reference, equal to it to round-off (test_estimator_robot_state_compiled.py).
"""

from __future__ import annotations

from bisect import bisect_left, bisect_right
from collections import deque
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
    JimiModel,
    build_model,
    model_to_thesis,
    thesis_velocity_map,
)
from jimi_description.params import RobotParams
from jimi_estimator import momentum_kernels as mk
from jimi_estimator.errors import EstimatorParameterError, MeasurementError, check_range
from jimi_estimator.finite_diff import BackwardDifferentiator

FloatArray = NDArray[np.float64]
BODIES = ('body', 'thigh', 'shank')
_FRAMES = {'body': 'body_com', 'thigh': 'thigh_com', 'shank': 'shank_com'}
_HISTORY = 0.2  # joint angle history kept for latency matching [s]
_NX = 8  # momentum EKF states
_MAX_GAP = 0.1  # a longer silence of the joints restarts the momentum EKF [s]
_MAX_EARLY = 64  # poses kept that were captured after the newest joint sample
_START_SPAN = 0.01  # poses this far apart give the starting base velocity [s]
_NO_FOOT = np.zeros(2)  # flight: no foot force map
_LINK_COM = {'body': 0, 'thigh': 1, 'shank': 2}  # planar.O_LINK_COM order

STATUS_OK = 0
STATUS_POSE_STALE = 1
STATUS_JOINTS_STALE = 2
STATUS_BODY_SWITCHED = 4
CONTACT_UNKNOWN, CONTACT_FLIGHT, CONTACT_STANCE = 0, 1, 2
BACKENDS = ('compiled', 'pinocchio')


@dataclass(frozen=True)
class StateConfig:
    """Tuning of the robot state estimator (validated)."""

    pose_timeout: float = 0.03  # a body pose older than this is stale [s]
    joints_timeout: float = 0.02  # joint angles older than this are stale [s]
    switch_time_constant: float = 0.1  # decay of the switch offset [s]
    position_std: float = 5e-4  # Vicon position noise [m]
    angle_std: float = 2e-3  # Vicon angle noise [rad]
    accel_std: float = 2.0  # white-acceleration process noise of the base [m/s^2, rad/s^2]
    contact_height: float = 0.002  # foot height below which touchdown is possible [m]
    contact_speed: float = 0.3  # touchdown: the foot does not rise faster than this [m/s]
    touchdown_speed: float = 0.1  # ... and comes down faster than this, or pushes [m/s]
    base_model: str = 'momentum'  # 'momentum' (centroidal EKF) or 'kinematic' (CV filter)
    liftoff_height: float = 0.008  # foot height above which the foot is in flight [m]
    liftoff_force: float = 1.0  # stance ends when the vertical contact force is below [N]
    contact_force: float = 20.0  # ... once it was above this in the stance [N]
    contact_samples: int = 2  # consecutive joint samples that confirm a contact change [-]
    # No touchdown this soon after a lift-off unless the foot is well below the ground: the
    # leg's retraction right after lift-off reads, through differentiated encoders, as a foot
    # coming down (seen live: touchdowns 4 ms after lift-off, each absorbing the momentum)
    min_flight: float = 0.02  # [s]
    momentum_std: float = 0.5  # flight model error of the centroidal momentum [N, N m]
    pose_std: float = 0.02  # base pose random walk beside the momentum [m/sqrt(s), rad/sqrt(s)]
    external_force_std: float = 20.0  # random walk of a force besides the foot's [N/sqrt(s)]
    grf_std: float = 300.0  # stance: unknown ground force (white) [N]
    impulse_std: float = 5.0  # touchdown impulse through the foot [N s]
    foot_speed_std: float = 0.01  # stance: zero foot velocity pseudo-measurement [m/s]
    # Joint rates from a constant-velocity Kalman filter on the joint angles, with this white
    # acceleration [rad/s^2/sqrt(Hz)]; 0 = the rates as given (or differentiated). The driver
    # differentiates encoder angles: the hypocycloid's counts step theta_j by 2 pi / counts
    # (0.77 mrad at 8192), ~0.3 rad/s rms of rate noise at 1 kHz that the momentum EKF turns
    # into a noisy body rate. The angle noise is that quantization (uniform: step / sqrt(12)).
    joint_accel_std: float = 0.0
    backend: str = 'compiled'  # rigid-body and EKF evaluation: 'compiled' or 'pinocchio'

    def __post_init__(self) -> None:
        """Validate."""
        if self.backend not in BACKENDS:
            raise EstimatorParameterError(
                f'backend = {self.backend!r}: allowed {", ".join(BACKENDS)}'
            )
        check_range('joint_accel_std', self.joint_accel_std, 0.0, 1e6)
        check_range('pose_timeout', self.pose_timeout, 1e-4, 10.0)
        check_range('joints_timeout', self.joints_timeout, 1e-4, 10.0)
        check_range('switch_time_constant', self.switch_time_constant, 1e-4, 10.0)
        check_range('position_std', self.position_std, 1e-7, 1.0)
        check_range('angle_std', self.angle_std, 1e-7, 1.0)
        check_range('accel_std', self.accel_std, 1e-3, 1e5)
        check_range('contact_height', self.contact_height, 0.0, 1.0)
        check_range('contact_speed', self.contact_speed, 0.0, 100.0)
        check_range('touchdown_speed', self.touchdown_speed, 0.0, 100.0)
        if self.base_model not in ('momentum', 'kinematic'):
            raise EstimatorParameterError(
                f'base_model = {self.base_model!r}: allowed momentum, kinematic'
            )
        check_range('liftoff_height', self.liftoff_height, self.contact_height, 1.0)
        check_range('contact_force', self.contact_force, -1e4, 1e4)
        check_range('liftoff_force', self.liftoff_force, -1e4, self.contact_force)
        check_range('contact_samples', self.contact_samples, 1, 1000)
        check_range('min_flight', self.min_flight, 0.0, 1.0)
        check_range('momentum_std', self.momentum_std, 1e-6, 1e4)
        check_range('pose_std', self.pose_std, 0.0, 100.0)
        check_range('external_force_std', self.external_force_std, 0.0, 1e5)
        check_range('grf_std', self.grf_std, 1e-3, 1e6)
        check_range('impulse_std', self.impulse_std, 0.0, 1e4)
        check_range('foot_speed_std', self.foot_speed_std, 1e-5, 10.0)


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
    # Python floats (1.5 kHz of poses): a NaN or inf anywhere makes the sum non-finite
    px, py, pz = (float(c) for c in position)
    qx, qy, qz, qw = (float(c) for c in quat_xyzw)
    if not math.isfinite(px + py + pz + qx + qy + qz + qw + float(t)):
        raise MeasurementError(f'non-finite pose of {body!r}')
    norm = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
    if norm < 0.5:  # the Tracker sends zeros for an occluded body
        raise MeasurementError(f'{body!r}: invalid (occluded) orientation')
    x, y, z, w = qx / norm, qy / norm, qz / norm, qw / norm
    # the rotation matrix's R[0, 2] and R[2, 2] (unit quaternion)
    theta = math.atan2(-2.0 * (x * z + w * y), 1.0 - 2.0 * (x * x + y * y))
    return Pose(body, float(t), px, pz, theta)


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

    @property
    def rate(self) -> float:
        return float(self.x[1])


class _ScalarCvFilter:
    """_CvFilter in scalar arithmetic (backend 'compiled'): the same equations, no numpy."""

    def __init__(self, meas_std: float, accel_std: float):
        self.r = meas_std**2
        self.q = accel_std**2
        self.x0, self.x1 = 0.0, 0.0
        self.p00, self.p01, self.p11 = 1.0, 0.0, 100.0
        self.t: float | None = None

    @property
    def x(self) -> FloatArray:
        return np.array([self.x0, self.x1])

    @property
    def rate(self) -> float:
        return self.x1

    def update(self, t: float, z: float) -> None:
        if self.t is None:
            self.x0, self.x1 = z, 0.0
            self.t = t
            return
        dt = t - self.t
        if dt <= 0:
            return
        q = self.q
        x0 = self.x0 + dt * self.x1
        a00, a01 = self.p00 + dt * self.p01, self.p01 + dt * self.p11  # F P
        p00 = a00 + a01 * dt + q * (dt**3 / 3)
        p01 = a01 + q * (dt**2 / 2)
        p11 = self.p11 + q * dt
        s = p00 + self.r
        k0, k1 = p00 / s, p01 / s
        innovation = z - x0
        self.x0, self.x1 = x0 + k0 * innovation, self.x1 + k1 * innovation
        # Joseph form with I - K H = [[1 - k0, 0], [-k1, 1]]
        m00, m10 = 1.0 - k0, -k1
        b00, b01 = m00 * p00, m00 * p01
        b10, b11 = m10 * p00 + p01, m10 * p01 + p11
        self.p00 = b00 * m00 + self.r * k0 * k0
        self.p01 = b00 * m10 + b01 + self.r * k0 * k1
        self.p11 = b10 * m10 + b11 + self.r * k1 * k1
        self.t = t


class _MomentumEkf:
    """EKF on x = [x_h, z_h, theta_b (model), p_x, p_z, L_y, f_x, f_z] (world, L about the CoM).

    Units: m, m, rad, kg m/s, kg m/s, kg m^2/s, N, N. f is a slowly varying external force on
    the CoM outside the foot (a hand or a stand holding the robot, boom friction); it stays
    frozen in stance, where it could not be told from the ground force. Stepped at the joint
    samples; see the module docstring for the model.
    """

    def __init__(self, config: StateConfig):
        self.c = config
        self.compiled = config.backend == 'compiled'
        self._noise = np.array(
            [config.pose_std, config.momentum_std, config.grf_std, config.external_force_std]
        )
        self._times: deque[float] = deque()  # history times, for bisection
        self.x = np.zeros(_NX)
        self.P = np.diag([1e-4, 1e-4, 1e-3, 1e2, 1e2, 1e1, 1.0, 1.0])  # f: ~1 N at start
        self.t: float | None = None
        self.disp = np.zeros(3)  # pose displacement predicted since the start [m, m, rad]
        self.history: deque[tuple[float, FloatArray]] = deque()

    def start(self, t: float, pose: FloatArray, h: FloatArray) -> None:
        self.x = np.concatenate([pose, h, np.zeros(2)])
        self.t = t
        self.history.clear()
        self._times.clear()
        self.history.append((t, self.disp.copy()))
        self._times.append(t)

    def predict(
        self,
        t: float,
        vb: FloatArray,
        gravity_force: float,
        dvb_dh: FloatArray,
        foot_r: FloatArray | None,
    ) -> None:
        """Step to t with base velocity vb [m/s, m/s, rad/s] (from h and the joint rates).

        foot_r: foot minus CoM (x, z) [m] in stance (the ground force acts there), else None.
        """
        assert self.t is not None
        dt = t - self.t
        if dt <= 0.0:
            return
        if self.compiled:
            mk.predict(
                self.x, self.P, dt, vb, gravity_force, dvb_dh, foot_r is not None,
                _NO_FOOT if foot_r is None else foot_r, self._noise,
            )  # fmt: skip
            self._record(t, dt * vb)
            return
        step = dt * vb
        self.x[:3] += step
        self.x[3:5] += dt * self.x[6:8]
        self.x[4] -= dt * gravity_force
        F = np.eye(_NX)
        F[:3, 3:6] = dt * dvb_dh
        F[3:5, 6:8] = dt * np.eye(2)
        Q = np.zeros((_NX, _NX))
        # pose drift the momentum does not explain bounds the lag behind Vicon (model error)
        Q[:3, :3] = np.eye(3) * self.c.pose_std**2 * dt
        Q[3:6, 3:6] = np.eye(3) * self.c.momentum_std**2 * dt
        if foot_r is not None:
            G = self._force_map(foot_r)
            Q[3:6, 3:6] += G @ G.T * self.c.grf_std**2 * dt
        else:
            Q[6:8, 6:8] = np.eye(2) * self.c.external_force_std**2 * dt
        self.P = F @ self.P @ F.T + Q
        self._record(t, step)

    def _record(self, t: float, step: FloatArray) -> None:
        """Advance the clock and the predicted displacement; keep _HISTORY of it."""
        self.disp += step
        self.t = t
        self.history.append((t, self.disp.copy()))
        self._times.append(t)
        while self.history and t - self.history[0][0] > _HISTORY:
            self.history.popleft()
            self._times.popleft()

    @staticmethod
    def _force_map(foot_r: FloatArray) -> FloatArray:
        """d(p_x, p_z, L_y)/d(F_x, F_z) of a force at the foot (L_y about world +y)."""
        rx, rz = float(foot_r[0]), float(foot_r[1])
        return np.array([[1.0, 0.0], [0.0, 1.0], [rz, -rx]])

    def impulse(self, foot_r: FloatArray) -> None:
        """Touchdown: an unknown impulse through the foot."""
        G = self._force_map(foot_r)
        self.P[3:6, 3:6] += G @ G.T * self.c.impulse_std**2

    def update(self, H: FloatArray, residual: FloatArray, R: FloatArray) -> None:
        if self.compiled:  # R is diagonal at every caller
            mk.update(self.x, self.P, H, residual, np.ascontiguousarray(np.diag(R)))
            return
        S = H @ self.P @ H.T + R
        K = np.linalg.solve(S, H @ self.P).T
        self.x += K @ residual
        i_kh = np.eye(_NX) - K @ H
        self.P = i_kh @ self.P @ i_kh.T + K @ R @ K.T  # Joseph form
        self.P = 0.5 * (self.P + self.P.T)

    def displacement_since(self, t: float) -> FloatArray:
        """Pose displacement the filter predicted from t to now [m, m, rad]."""
        hist = self.history
        if not hist or t >= hist[-1][0]:
            return np.zeros(3)
        if t <= hist[0][0]:
            return self.disp - hist[0][1]
        k = bisect_left(self._times, t)
        t0, d0 = hist[k - 1]
        t1, d1 = hist[k]
        d = d0 + (d1 - d0) * (t - t0) / (t1 - t0)
        return self.disp - d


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
        self.compiled = c.backend == 'compiled'
        self._planar = planar.Planar(params)
        self._planar_out = np.empty(planar.N_OUT)
        self._kin_planar = np.empty(planar.N_OUT)
        self._Ab_inv = np.empty((3, 3))
        self._kin = np.empty(mk.N_K)
        cv = _ScalarCvFilter if self.compiled else _CvFilter
        self._base = [
            _CvFilter(c.position_std, c.accel_std),
            _CvFilter(c.position_std, c.accel_std),
            _CvFilter(c.angle_std, c.accel_std),
        ]
        self._joints: FloatArray | None = None  # [hip, knee] [rad]
        self._joint_rates: FloatArray | None = None
        self._joints_t: float | None = None
        self._joint_fd = BackwardDifferentiator(1, 2)
        self._joint_filters = [  # joint_accel_std > 0: hip, knee rate filters
            cv(
                (2.0 * math.pi / params.actuators[name].encoder_counts)
                / (math.sqrt(12.0) * params.actuators[name].G_je),
                c.joint_accel_std,
            )
            for name in ('hip', 'knee')
        ]
        self._history: deque[tuple[float, FloatArray]] = deque()
        self._history_times: deque[float] = deque()  # the same times, for bisection
        self._latest: dict[str, Pose] = {}
        self.source: str = ''
        self._offset = np.zeros(3)
        self._offset_t = 0.0
        self._switched = False
        self.rejected = 0
        self.switches = 0
        self.momentum = c.base_model == 'momentum'
        self._ekf = _MomentumEkf(c)
        self._pose_t: float | None = None  # capture time of the newest pose used [s]
        self._efforts: FloatArray | None = None  # measured joint torques [N m]
        self._stance = False
        self._vicon_foot_z = math.inf  # foot height of the newest pose alone [m]
        self._stance_t = -math.inf  # joint time of the last touchdown [s]
        self._flight_t = -math.inf  # joint time of the last lift-off [s]
        self._loaded = False  # the contact force reached contact_force in this stance
        self._early: deque[Pose] = deque()  # poses waiting for the joints to catch up
        self._first: tuple[str, float, FloatArray] | None = None  # (body, t, base) at start
        self._Ag: FloatArray | None = None  # centroidal map rows of the last joint sample
        self._pending = 0  # consecutive samples disagreeing with the contact state
        self._grf = np.full(2, np.nan)  # torque-implied ground force on the foot [N]
        self.mass = float(pin.computeTotalMass(self.model))
        self._pose_H = np.zeros((3, _NX))  # a pose measures the base pose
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
        if self._joints_t is not None and t < self._joints_t:
            self.rejected += 1
            raise MeasurementError(f'joint stamp {t} before {self._joints_t}')
        angles = np.array([hip, knee], dtype=float)
        if self.config.joint_accel_std > 0.0:
            if self._joints_t is not None and t - self._joints_t > _MAX_GAP:
                for f in self._joint_filters:
                    f.t = None  # joints were silent: restart from the next angles
            for f, angle in zip(self._joint_filters, angles, strict=True):
                f.update(t, float(angle))
            self._joint_rates = np.array([f.rate for f in self._joint_filters])
        elif rates is not None:
            self._joint_rates = np.asarray(rates, dtype=float)
        elif self._joints_t is None or t > self._joints_t:
            fd = self._joint_fd.push(t, angles)
            self._joint_rates = np.zeros(2) if fd is None else np.asarray(fd, float)
        self._joints = angles
        self._joints_t = t
        self._history.append((t, angles))
        self._history_times.append(t)
        while self._history and t - self._history[0][0] > _HISTORY:
            self._history.popleft()
            self._history_times.popleft()
        self._efforts = None if efforts is None else np.asarray(efforts, dtype=float)
        if self.momentum and self._ekf.t is not None:
            if t - self._ekf.t > _MAX_GAP:
                self._ekf.t = None  # joints were silent: restart from the next pose
            else:
                self._step(t)
        while self._early and self._early[0].t <= t:
            self._fuse_pose(self._early.popleft())

    # --- momentum EKF -------------------------------------------------------------------
    def _kinematics(self, q: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Centroidal map rows (p_x, p_z, L_y) 3x5, CoM (x, z), foot (x, z), foot J 2x5."""
        if self.compiled:
            out = self._planar.evaluate(q, np.zeros(self.model.nv))
            return (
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
        return Ag, com, np.array([foot[0], foot[2]]), J

    def _q_now(self) -> FloatArray:
        assert self._joints is not None
        q = np.zeros(self.model.nq)
        q[:3] = self._ekf.x[:3]
        q[IDX_HIP], q[IDX_KNEE] = self._joints
        return q

    def _joint_v(self) -> FloatArray:
        return np.zeros(2) if self._joint_rates is None else self._joint_rates

    def _step(self, t: float) -> None:
        """Contact decision, then EKF prediction to the joint sample t and stance constraint."""
        if self.compiled:
            self._step_compiled(t)
            return
        ekf, c = self._ekf, self.config
        q, vj = self._q_now(), self._joint_v()
        Ag, com, foot, J = self._kinematics(q)
        Ab_inv = np.linalg.inv(Ag[:, :3])
        vb = Ab_inv @ (ekf.x[3:6] - Ag[:, 3:] @ vj)
        foot_vz = float(J[1, :3] @ vb + J[1, 3:] @ vj)
        self._Ag = Ag  # for the output (depends on theta_b and the joints only)
        near = self._stance or float(foot[1]) <= self.config.contact_height
        # the contact force only matters at the ground: skip its dynamics in flight (CPU)
        self._grf = (
            self._contact_force(q, np.concatenate([vb, vj]), J)
            if near
            else np.where(self._efforts is None, np.nan, np.zeros(2))
        )
        self._update_contact(t, float(foot[1]), foot_vz, com, foot)
        r = foot - com
        ekf.predict(t, vb, self.mass * self.gravity, Ab_inv, r if self._stance else None)
        if self._stance:
            # rigid no-slip contact: the foot does not move (3.34)
            Hh = J[:, :3] @ Ab_inv
            foot_v = Hh @ (ekf.x[3:6] - Ag[:, 3:] @ vj) + J[:, 3:] @ vj
            H = np.zeros((2, _NX))
            H[:, 3:6] = Hh
            ekf.update(H, -foot_v, np.eye(2) * c.foot_speed_std**2)

    def _step_compiled(self, t: float) -> None:
        """`_step` with momentum_kernels and jimi_description.planar (same equations)."""
        ekf, c = self._ekf, self.config
        q, vj = self._q_now(), self._joint_v()
        efforts = self._efforts
        # a buffer of its own: its A_g and J are used until the next joint sample
        kin, out, Ab_inv = self._kin, self._kin_planar, self._Ab_inv
        mk.kinematics(
            q, vj, ekf.x[3:6], _NO_FOOT if efforts is None else efforts, efforts is not None,
            self._stance, c.contact_height, self._planar.P, out, Ab_inv, kin,
        )  # fmt: skip
        A_g = planar.block(out, planar.O_A_G, 3, 5)
        self._Ag = A_g
        foot = kin[mk.K_FOOT : mk.K_FOOT + 2]
        com = kin[mk.K_COM : mk.K_COM + 2]
        self._grf = kin[mk.K_GRF : mk.K_GRF + 2].copy()
        self._update_contact(t, float(foot[1]), float(kin[mk.K_FOOT_VZ]), com, foot)
        vb = kin[mk.K_VB : mk.K_VB + 3]
        J = planar.block(out, planar.O_J_FOOT, 2, 5)
        ekf.predict(t, vb, self.mass * self.gravity, Ab_inv, foot - com if self._stance else None)
        if self._stance:
            mk.stance_update(ekf.x, ekf.P, J, Ab_inv, A_g, vj, c.foot_speed_std**2)

    def _contact_force(self, q: FloatArray, v: FloatArray, J: FloatArray) -> FloatArray:
        """Ground force on the foot [N] (x, z) that keeps it fixed, or NaN without torques.

        Rigid contact (3.34): M a + b = S^T tau + J^T f and J a + Jdot v = 0, so
        f = -(J M^-1 J^T)^-1 (J M^-1 (S^T tau - b) + Jdot v), with the measured joint torques.
        It is the force the simulator's contact carries; it falls to zero at lift-off.
        """
        if self._efforts is None:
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
        tau[IDX_HIP], tau[IDX_KNEE] = self._efforts
        Minv_Jt = np.linalg.solve(M, J.T)
        rhs = J @ np.linalg.solve(M, tau - b) + drift
        return np.asarray(-np.linalg.solve(J @ Minv_Jt, rhs), dtype=float)

    def _update_contact(
        self, t: float, foot_z: float, foot_vz: float, com: FloatArray, foot: FloatArray
    ) -> None:
        c = self.config
        fz = float(self._grf[1])
        if self._stance:
            # The filter pins the foot in stance, so the height evidence is the newest Vicon
            # pose's own (latency-late) foot height; the contact force ends a stance at once.
            # (only a pose captured in this stance counts: one from before touchdown is high)
            vicon_high = (
                self._vicon_foot_z > c.liftoff_height
                and self._pose_t is not None
                and self._pose_t > self._stance_t
            )
            # The force ends a stance only once it carried the robot: a touchdown declared a
            # little early, or stiff actuators still on flight torques, pull (f_z < 0) at first.
            self._loaded = self._loaded or (math.isfinite(fz) and fz >= c.contact_force)
            other = vicon_high or (self._loaded and fz < c.liftoff_force)
        else:
            # At the ground and coming down (an impact), or resting on it and pushing; right
            # after lift-off the foot is still at the ground but rises and pulls (f_z < 0).
            pushing = not math.isfinite(fz) or fz >= c.liftoff_force
            settled = t - self._flight_t >= c.min_flight
            other = foot_z <= c.contact_height and (
                (settled and foot_vz <= -c.touchdown_speed)
                or (settled and pushing and foot_vz <= c.contact_speed)
                or foot_z <= -c.liftoff_height  # well below the ground: on it, whatever v says
            )
        self._pending = self._pending + 1 if other else 0
        if self._pending >= c.contact_samples:
            self._stance = not self._stance
            self._pending = 0
            self._loaded = False
            if self._stance:
                self._stance_t = t
                self._ekf.impulse(foot - com)
            else:
                self._flight_t = t

    def joints_at(self, t: float) -> FloatArray:
        """Joint angles interpolated at t (a pose's capture time) from the recent history."""
        assert self._joints is not None
        hist = self._history
        if len(hist) < 2 or t >= hist[-1][0]:
            return self._joints
        k = bisect_right(self._history_times, t)
        if k == 0:
            return hist[0][1].copy()
        (t0, a0), (t1, a1) = hist[k - 1], hist[k]
        if t1 == t0:
            return a1.copy()
        return (a1 - a0) / (t1 - t0) * (t - t0) + a0  # np.interp's formula

    def _base_from_pose(self, pose: Pose, joints: FloatArray) -> FloatArray:
        """[x_h, z_h, theta_b] that puts the body's CoM frame at the measured pose."""
        hip, knee = float(joints[0]), float(joints[1])
        theta_b = {'body': pose.theta, 'thigh': pose.theta - hip}.get(
            pose.body, pose.theta - hip - knee
        )
        q = np.zeros(self.model.nq)
        q[IDX_BODY], q[IDX_HIP], q[IDX_KNEE] = theta_b, hip, knee
        if self.compiled:
            out = self._planar_out
            planar.evaluate(q, np.zeros(self.model.nv), self._planar.P, out)
            k = planar.O_LINK_COM + 2 * _LINK_COM[pose.body]
            return np.array([pose.x - out[k], pose.z - out[k + 1], theta_b])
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
        assert self._joints_t is not None
        if self.momentum and self._ekf.t is not None and pose.t > self._joints_t:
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
        base = self._base_from_pose(pose, self.joints_at(pose.t))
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
        assert self._joints_t is not None
        assert self._joints is not None
        q = np.zeros(self.model.nq)
        q[:3] = base
        q[IDX_HIP], q[IDX_KNEE] = self._joints
        Ag = self._kinematics(q)[0]
        self._ekf.start(self._joints_t, base, Ag @ np.concatenate([vb, self._joint_v()]))
        # Starting (or restarting) with the foot at the ground: stance, so the foot constraint
        # gives the base velocity at once (the start assumes the base at rest).
        foot_z = float(model_to_thesis(q, self.params)[4])
        self._stance, self._pending, self._loaded = foot_z <= self.config.liftoff_height, 0, False
        self._stance_t = self._joints_t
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
        if self._joints is None or not self._started():
            return None
        flags = STATUS_OK
        pose_t = self._pose_t if self.momentum else self._base[0].t
        assert pose_t is not None and self._joints_t is not None
        pose_age = t - pose_t
        if pose_age > self.config.pose_timeout:
            flags |= STATUS_POSE_STALE
        if t - self._joints_t > self.config.joints_timeout:
            flags |= STATUS_JOINTS_STALE
        if self._switched:
            flags |= STATUS_BODY_SWITCHED
            self._switched = False
        q = np.zeros(self.model.nq)
        v = np.zeros(self.model.nv)
        q[IDX_HIP], q[IDX_KNEE] = self._joints
        v[IDX_HIP], v[IDX_KNEE] = self._joint_v()
        if self.momentum:
            ekf = self._ekf
            assert ekf.t is not None
            q[:3] = ekf.x[:3]
            Ag = self._Ag if self._Ag is not None else self._kinematics(q)[0]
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
        if self.compiled:
            return self._derived_compiled(t, q, v, flags, pose_age)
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
        contact, grf = self._contact(float(foot[2]), float(foot_v[2]), flags)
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
            grf=grf,
        )

    def _contact(self, foot_z: float, foot_vz: float, flags: int) -> tuple[int, FloatArray]:
        """RobotState contact and ground force of the output (foot height [m], rate [m/s])."""
        c = self.config
        grf = np.full(2, np.nan)
        if self.momentum:
            contact = CONTACT_STANCE if self._stance else CONTACT_FLIGHT
            grf = self._grf.copy() if self._stance else np.where(np.isnan(self._grf), np.nan, 0.0)
        else:
            contact = (
                CONTACT_STANCE
                if foot_z <= c.contact_height and abs(foot_vz) <= c.contact_speed
                else CONTACT_FLIGHT
            )
        if flags & STATUS_POSE_STALE:
            contact = CONTACT_UNKNOWN
        return contact, grf

    def _derived_compiled(
        self, t: float, q: FloatArray, v: FloatArray, flags: int, pose_age: float
    ) -> RobotStateEstimate:
        """`_derived` from one jimi_description.planar evaluation (same quantities)."""
        out = self._planar.evaluate(q, v)
        mass = self._planar.mass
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
        contact, grf = self._contact(fz, fvz, flags)
        theta_b = float(q[IDX_BODY])
        theta_t = theta_b + float(q[IDX_HIP])
        w_b = float(v[IDX_BODY])
        w_t = w_b + float(v[IDX_HIP])
        # thesis q = [theta_s, theta_t, theta_b, x_f, z_f]: the link angles and the foot
        return RobotStateEstimate(
            t=t,
            q=q,
            v=v,
            thesis_q=np.array([theta_t + float(q[IDX_KNEE]), theta_t, theta_b, fx, fz]),
            thesis_v=np.array([w_t + float(v[IDX_KNEE]), w_t, w_b, fvx, fvz]),
            total_mass=mass,
            com=com,
            com_rate=com_rate,
            p_c=p_c,
            l_c=float(out[planar.O_L_C]),
            leg_angle=angle,
            leg_length=length,
            leg_angle_rate=angle_rate,
            leg_length_rate=length_rate,
            contact=contact,
            source_body=self.source,
            pose_age=pose_age,
            status_flags=flags,
            grf=grf,
        )
