"""The robot state estimator's EKF on the base pose and the centroidal momentum (5.6, 3.34).

x = [x_h, z_h, theta_b, p_x, p_z, L_y, f_x, f_z], stepped at every joint sample. The base
velocity is not a state: v_b = A_b^-1 (h - A_j v_j) (A_g the centroidal map), so the reaction
of the body to the leg's swing comes from the measured joint rates and not from differenced
Vicon noise. Flight: h only changes by gravity (ballistic, L_y constant) and the external
force f. Stance (rigid no-slip contact, 3.34): the unknown ground force is process noise
acting on h through the foot (so the angular momentum about the foot stays consistent), and a
touchdown inflates P by an impulse through the foot (impact map 3.43 conserves the angular
momentum about the foot). It keeps HISTORY of its predicted pose displacement, so that a late
pose updates the current state with the innovation at its capture time. backend 'compiled'
runs the steps in momentum_kernels (numba), 'pinocchio' in numpy.
"""

from __future__ import annotations

from bisect import bisect_left
from collections import deque

import numpy as np
from numpy.typing import NDArray

from jimi_estimator import momentum_kernels as mk
from jimi_estimator.robot_state_config import HISTORY, StateConfig

FloatArray = NDArray[np.float64]
NX = 8  # momentum EKF states
NO_FOOT = np.zeros(2)  # flight: no foot force map


class MomentumEkf:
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
        self.x = np.zeros(NX)
        self.P = np.diag([1e-4, 1e-4, 1e-3, 1e2, 1e2, 1e1, 1.0, 1.0])  # f: ~1 N at start
        self.t: float | None = None
        self.disp = np.zeros(3)  # pose displacement predicted since the start [m, m, rad]
        self.history: deque[tuple[float, FloatArray]] = deque()

    def start(self, t: float, pose: FloatArray, h: FloatArray) -> None:
        """(Re)start at t from a base pose [m, m, rad] and momentum h (f = 0)."""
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
                NO_FOOT if foot_r is None else foot_r, self._noise,
            )  # fmt: skip
            self._record(t, dt * vb)
            return
        step = dt * vb
        self.x[:3] += step
        self.x[3:5] += dt * self.x[6:8]
        self.x[4] -= dt * gravity_force
        F = np.eye(NX)
        F[:3, 3:6] = dt * dvb_dh
        F[3:5, 6:8] = dt * np.eye(2)
        Q = np.zeros((NX, NX))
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
        """Advance the clock and the predicted displacement; keep HISTORY of it."""
        self.disp += step
        self.t = t
        self.history.append((t, self.disp.copy()))
        self._times.append(t)
        while self.history and t - self.history[0][0] > HISTORY:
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
        """Measurement update (Joseph form) with the residual z - H x and its covariance R."""
        if self.compiled:  # R is diagonal at every caller
            mk.update(self.x, self.P, H, residual, np.ascontiguousarray(np.diag(R)))
            return
        S = H @ self.P @ H.T + R
        K = np.linalg.solve(S, H @ self.P).T
        self.x += K @ residual
        i_kh = np.eye(NX) - K @ H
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
