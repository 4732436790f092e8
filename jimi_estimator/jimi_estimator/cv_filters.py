"""Constant-velocity Kalman filters on one coordinate (position + rate), irregular dt.

CvFilter is the numpy form; ScalarCvFilter the same equations in Python floats (backend
'compiled', where the joint rate filters run at every joint sample).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


class CvFilter:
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
        """Predict to t and fuse the position z (the first one starts the filter at rest)."""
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
        """Move the position estimate by offset (re-referencing to another source)."""
        self.x[0] += offset

    @property
    def rate(self) -> float:
        """The rate estimate."""
        return float(self.x[1])


class ScalarCvFilter:
    """CvFilter in scalar arithmetic (backend 'compiled'): the same equations, no numpy."""

    def __init__(self, meas_std: float, accel_std: float):
        self.r = meas_std**2
        self.q = accel_std**2
        self.x0, self.x1 = 0.0, 0.0
        self.p00, self.p01, self.p11 = 1.0, 0.0, 100.0
        self.t: float | None = None

    @property
    def x(self) -> FloatArray:
        """The state [position, rate]."""
        return np.array([self.x0, self.x1])

    @property
    def rate(self) -> float:
        """The rate estimate."""
        return self.x1

    def update(self, t: float, z: float) -> None:
        """Predict to t and fuse the position z (the first one starts the filter at rest)."""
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
