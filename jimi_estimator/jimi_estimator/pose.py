"""A Vicon body pose reduced to the sagittal plane, and its reading from a quaternion."""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np
from numpy.typing import NDArray

from jimi_estimator.errors import MeasurementError

FloatArray = NDArray[np.float64]
BODIES = ('body', 'thigh', 'shank')  # preference order of the base source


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
