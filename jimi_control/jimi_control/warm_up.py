"""Load the controller's compiled kernels and OSQP before the first state arrives.

The first control step loads the numba caches of the rigid-body kernels (~0.35 s) and the
first stance sets OSQP up (~7 ms). Paid after arming, in real time, that is a lost first
stance, so the node runs a throwaway controller through flight and stance when it is built.
"""

from __future__ import annotations

import numpy as np

from jimi_control.controller import CentroidalController, EstimatedState
from jimi_control.gains import ControlGains
from jimi_description.params import RobotParams

STANDING_Q = np.array([0.0, 0.75, 0.0, 0.4, -0.8])  # [m, m, rad, rad, rad]
STEP = 1e-3  # [s]
WARM_STEPS = 100  # steps per phase: longer than the phase machine's debounce and dwell


def controller(params: RobotParams, gains: ControlGains, backend: str = 'compiled') -> None:
    """Step throwaway controllers through flight, stance and flight: both flight laws.

    (The joint-space flight law, `flight_joint_kp` > 0, runs the leg IK kernel; a parameter
    change may switch to it while hopping.)
    """
    joint_pd = gains.with_updates({'flight_joint_kp': 100.0, 'flight_joint_kd': 5.0})
    polar = gains.with_updates({'flight_joint_kp': 0.0})
    for variant in (polar, joint_pd):
        _hop_once(CentroidalController(params, variant, backend=backend), params)


def _hop_once(core: CentroidalController, params: RobotParams) -> None:
    core.arm(True)
    weight = np.array([0.0, params.total_mass * params.plane_gravity])  # [N]
    t = 0.0
    for contact, grf in ((1, np.zeros(2)), (2, weight), (1, np.zeros(2))):
        for _ in range(WARM_STEPS):
            core.step(t, EstimatedState(t, STANDING_Q, np.zeros(5), contact, grf))
            t += STEP
