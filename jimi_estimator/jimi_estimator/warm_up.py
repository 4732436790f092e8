"""Load the estimators' compiled kernels before the first sample arrives.

A numba kernel loads its on-disk cache at its first call: 10-350 ms per module, paid by the
first joint sample, the first pose and the first touchdown. Met in real time that stall is a
missed stance (the robot falls after arming), so a node runs these on throwaway filters when
it is built. Kernels are process-wide: the filters that follow start warm.
"""

from __future__ import annotations

import math

import numpy as np

from jimi_description.params import HypoSeaParams, RobotParams
from jimi_estimator.filters import FilterConfig, Measurement
from jimi_estimator.hyposea_ekf import CompiledHypoSeaEkf
from jimi_estimator.online_id import CompiledElectricalTracker
from jimi_estimator.robot_state import Pose, RobotStateEstimator, StateConfig

WARM_SAMPLES = 80  # joint samples of the robot-state sequence: two contact switches [1 ms]


def hyposea(params: HypoSeaParams, config: FilterConfig | None = None) -> None:
    """Step a compiled HypoSEA EKF and R_m tracker (encoder samples, then a torque one)."""
    ekf = CompiledHypoSeaEkf(params, config or FilterConfig())
    tracker = CompiledElectricalTracker(params.R_m, params.K_T, params.L_m)
    for k in range(4):
        tau = math.nan if k < 3 else 1.0  # the spring-torque channel arrives late
        ekf.step(Measurement(k * 1e-3, 1.0, 0.1 * k, 0.01, 5.0, tau))
        tracker.update(k * 1e-3, 5.0, 1.0, 1.0)


def robot_state(params: RobotParams, config: StateConfig | None = None) -> None:
    """Run a compiled state estimator through flight, touchdown, lift-off and a body switch."""
    est = RobotStateEstimator(params, config)
    for k in range(WARM_SAMPLES):
        t = k * 1e-3
        est.add_joints(t, 0.4, -0.8, None, np.array([1.0, 2.0]))
        if k % 4 == 0:  # the Vicon rate; the body drops to the ground and back every 25 ms
            body = 'body' if k < WARM_SAMPLES // 2 else 'thigh'
            height = 0.9 if (k // 25) % 2 == 0 else 0.7
            est.add_pose(Pose(body, t, 0.0, height, 0.0))
        est.estimate(t)
