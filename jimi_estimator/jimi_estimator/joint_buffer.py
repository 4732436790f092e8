"""The robot state estimator's joint angles: the newest sample, its rates, a short history.

Rates are the given ones, or those of a constant-velocity filter per joint (joint_accel_std >
0: the driver's rates differentiate quantized encoder angles), or backward differences of the
angles. The history (HISTORY) gives the joint angles at a pose's capture time.
"""

from __future__ import annotations

from bisect import bisect_right
from collections import deque
import math

import numpy as np
from numpy.typing import NDArray

from jimi_description.params import RobotParams
from jimi_estimator.cv_filters import CvFilter, ScalarCvFilter
from jimi_estimator.finite_diff import BackwardDifferentiator
from jimi_estimator.robot_state_config import HISTORY, MAX_GAP, StateConfig

FloatArray = NDArray[np.float64]


class JointBuffer:
    """Hip and knee angles [rad] and rates [rad/s] of the newest sample, and their history."""

    def __init__(self, params: RobotParams, config: StateConfig):
        cv = ScalarCvFilter if config.backend == 'compiled' else CvFilter
        self.filtered = config.joint_accel_std > 0.0
        self.angles: FloatArray | None = None  # [hip, knee] [rad]
        self.rates: FloatArray | None = None
        self.t: float | None = None
        self._fd = BackwardDifferentiator(1, 2)
        self._filters: list[CvFilter | ScalarCvFilter] = [  # filtered: hip, knee rate filters
            cv(
                # the angle noise is the encoder's quantization (uniform: step / sqrt(12))
                (2.0 * math.pi / params.actuators[name].encoder_counts)
                / (math.sqrt(12.0) * params.actuators[name].G_je),
                config.joint_accel_std,
            )
            for name in ('hip', 'knee')
        ]
        self._history: deque[tuple[float, FloatArray]] = deque()
        self._times: deque[float] = deque()  # the same times, for bisection

    def push(self, t: float, hip: float, knee: float, rates: FloatArray | None) -> None:
        """A checked sample at t [s] (not before the newest), with its rates if measured."""
        angles = np.array([hip, knee], dtype=float)
        if self.filtered:
            if self.t is not None and t - self.t > MAX_GAP:
                for f in self._filters:
                    f.t = None  # joints were silent: restart from the next angles
            for f, angle in zip(self._filters, angles, strict=True):
                f.update(t, float(angle))
            self.rates = np.array([f.rate for f in self._filters])
        elif rates is not None:
            self.rates = np.asarray(rates, dtype=float)
        elif self.t is None or t > self.t:
            fd = self._fd.push(t, angles)
            self.rates = np.zeros(2) if fd is None else np.asarray(fd, float)
        self.angles = angles
        self.t = t
        self._history.append((t, angles))
        self._times.append(t)
        while self._history and t - self._history[0][0] > HISTORY:
            self._history.popleft()
            self._times.popleft()

    def velocity(self) -> FloatArray:
        """The newest rates [rad/s] (zero before any)."""
        return np.zeros(2) if self.rates is None else self.rates

    def at(self, t: float) -> FloatArray:
        """Joint angles interpolated at t (a pose's capture time) from the recent history."""
        assert self.angles is not None
        hist = self._history
        if len(hist) < 2 or t >= hist[-1][0]:
            return self.angles
        k = bisect_right(self._times, t)
        if k == 0:
            return hist[0][1].copy()
        (t0, a0), (t1, a1) = hist[k - 1], hist[k]
        if t1 == t0:
            return a1.copy()
        return (a1 - a0) / (t1 - t0) * (t - t0) + a0  # np.interp's formula
