"""The Vicon -> robot frame map of the tilted backboard, and rotation helpers.

Frames (jimi_msgs/RobotState header): the robot moves in the x-z plane of `world` (x forward,
z up within the plane). The planarizing backboard leans by theta_B = pi/2 - acos(37/140)
~ 0.267 rad (thesis 7.2), so the robot's plane is not vertical in the Vicon frame. With the
Vicon world frame z up and its x axis (after `yaw`) along the backboard's horizontal edge, the
robot's axes expressed in the Vicon frame are

    x_w = (1, 0, 0),  z_w = (0, sin theta_B, cos theta_B),  y_w = z_w x x_w

(positive theta_B leans the plane's "up" towards Vicon +y), i.e. vicon_R_world =
Rz(yaw) Rx(-theta_B), and

    p_world = world_R_vicon (p_vicon - vicon_p_origin),  world_R_body = world_R_vicon vicon_R_body

with vicon_R_body = Rx(rx) Ry(ry) Rz(rz) from Tracker's Euler XYZ and positions in metres.
Gravity in `world` is then g cos(theta_B) along -z within the plane (the simulator's concern).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
import math

import numpy as np
from numpy.typing import NDArray

from jimi_hardware.errors import ConfigError
from jimi_hardware.vicon_stream import ViconItem

BACKBOARD_TILT = math.pi / 2.0 - math.acos(37.0 / 140.0)
"""theta_B of thesis 7.2 [rad] (0.26746, 15.3 deg)."""

FloatArray = NDArray[np.float64]


def rot_x(a: float) -> FloatArray:
    """Rotation matrix about x by a [rad]."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> FloatArray:
    """Rotation matrix about y by a [rad]."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> FloatArray:
    """Rotation matrix about z by a [rad]."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def euler_xyz(rx: float, ry: float, rz: float) -> FloatArray:
    """Vicon's Euler XYZ [rad]: R = Rx(rx) Ry(ry) Rz(rz) (written out: 1.5 kHz of poses)."""
    cx, sx, cy, sy = math.cos(rx), math.sin(rx), math.cos(ry), math.sin(ry)
    cz, sz = math.cos(rz), math.sin(rz)
    return np.array(
        [
            [cy * cz, -cy * sz, sy],
            [cx * sz + sx * sy * cz, cx * cz - sx * sy * sz, -sx * cy],
            [sx * sz - cx * sy * cz, sx * cz + cx * sy * sz, cx * cy],
        ]
    )


def quaternion_xyzw(R: FloatArray) -> tuple[float, float, float, float]:
    """Unit quaternion (x, y, z, w), w >= 0, of a rotation matrix (Shepperd's method)."""
    # Python floats throughout: numpy's per-element cost made this 10 % of the robot
    # process's CPU at 1500 poses/s (py-spy)
    (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = np.asarray(R, dtype=float).tolist()
    trace = m00 + m11 + m22
    if trace > 0.0:
        s = 2.0 * math.sqrt(1.0 + trace)
        w, x = 0.25 * s, (m21 - m12) / s
        y, z = (m02 - m20) / s, (m10 - m01) / s
    elif m00 > m11 and m00 > m22:
        s = 2.0 * math.sqrt(1.0 + m00 - m11 - m22)
        w, x = (m21 - m12) / s, 0.25 * s
        y, z = (m01 + m10) / s, (m02 + m20) / s
    elif m11 > m22:
        s = 2.0 * math.sqrt(1.0 + m11 - m00 - m22)
        w, x = (m02 - m20) / s, (m01 + m10) / s
        y, z = 0.25 * s, (m12 + m21) / s
    else:
        s = 2.0 * math.sqrt(1.0 + m22 - m00 - m11)
        w, x = (m10 - m01) / s, (m02 + m20) / s
        y, z = (m12 + m21) / s, 0.25 * s
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    if w < 0.0:
        norm = -norm
    return x / norm, y / norm, z / norm, w / norm


@dataclass(frozen=True)
class ViconToWorld:
    """The map from the Vicon frame to the robot's `world` frame (module docstring)."""

    tilt: float = BACKBOARD_TILT  # theta_B [rad]
    yaw: float = 0.0  # rotation of the backboard's horizontal edge from Vicon x about z [rad]
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)  # world origin in Vicon [m]

    def __post_init__(self) -> None:
        """Refuse values outside their range."""
        if not -math.pi / 2 < self.tilt < math.pi / 2:
            raise ConfigError(f'tilt = {self.tilt} rad is out of range: allowed (-pi/2, pi/2)')
        if not -math.pi <= self.yaw <= math.pi:
            raise ConfigError(f'yaw = {self.yaw} rad is out of range: allowed [-pi, pi]')
        if len(self.origin) != 3 or not all(math.isfinite(v) for v in self.origin):
            raise ConfigError(f'origin = {self.origin}: expected 3 finite values [m]')

    @cached_property
    def world_rotation(self) -> FloatArray:
        """Rotation taking Vicon-frame vectors into world: (Rz(yaw) Rx(-tilt))^T."""
        return (rot_z(self.yaw) @ rot_x(-self.tilt)).T

    @cached_property
    def _origin(self) -> FloatArray:
        return np.asarray(self.origin, dtype=float)

    def apply(self, item: ViconItem) -> tuple[FloatArray, FloatArray]:
        """(world position [m], world_R_body) of a Tracker item (mm, Euler XYZ rad)."""
        R = self.world_rotation
        p_vicon = np.asarray(item.translation_mm, dtype=float) * 1e-3
        position = R @ (p_vicon - self._origin)
        return position, R @ euler_xyz(*item.rotation_xyz)
