"""Compile (or load) every numba cache of the suite once: `python -m jimi_bringup.warm_cache`.

scripts/setup.sh runs it, so that no node or test spends seconds compiling its 1 kHz path
under a timeout (the on-disk caches then load in ~0.1 s per module).
"""

from __future__ import annotations

import math
import time

import numpy as np


def main() -> None:
    """Run each compiled path once; print how long it took."""
    start = time.perf_counter()
    from jimi_control.controller import CentroidalController, EstimatedState
    from jimi_control.stance_qp import StanceQP, StanceTargets
    from jimi_description.params import load_robot
    from jimi_estimator.filters import FilterConfig, Measurement
    from jimi_estimator.hyposea_ekf import CompiledHypoSeaEkf
    from jimi_estimator.online_id import CompiledElectricalTracker
    from jimi_estimator.robot_state import Pose, RobotStateEstimator
    from jimi_sim.physics.warm_cache import main as warm_simulator

    warm_simulator()
    robot = load_robot('design')
    controller = CentroidalController(robot)
    controller.arm(True)
    q = np.array([0.0, 0.75, 0.0, 0.4, -0.8])
    controller.step(0.0, EstimatedState(stamp=0.0, q=q, v=np.zeros(5)))
    snap = controller.dyn.snapshot(q, np.zeros(5))
    targets = StanceTargets(grf_z=100.0, com_torque=0.0, mu=0.5, torque_limit=np.full(2, 50.0))
    StanceQP(1.0).solve_snapshot(snap, targets)
    p = robot.actuators['knee']
    ekf = CompiledHypoSeaEkf(p, FilterConfig())
    tracker = CompiledElectricalTracker(p.R_m, p.K_T, p.L_m)
    for k in range(4):
        ekf.step(Measurement(k * 1e-3, 1.0, 0.1 * k, 0.01, 5.0, math.nan if k < 3 else 1.0))
        tracker.update(k * 1e-3, 5.0, 1.0, 1.0)
    est = RobotStateEstimator(robot)
    for k in range(20):
        t = k * 1e-3
        est.add_joints(t, 0.4, -0.8, None, np.array([1.0, 2.0]))
        est.add_pose(Pose('body', t, 0.0, 0.9, 0.0))
        est.estimate(t)
    print(f'numba caches ready in {time.perf_counter() - start:.2f} s')


if __name__ == '__main__':
    main()
