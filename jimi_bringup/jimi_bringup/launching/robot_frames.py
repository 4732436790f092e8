"""The URDF frames of planar JIMI from a RobotState (pure): what Foxglove's 3D panel needs.

jimi_description/urdf.py's chain is world -> base_x (prismatic x) -> base_z (prismatic z) ->
body (revolute about -y, theta_b) -> thigh (hip) -> shank (knee, at -L_thigh along the thigh)
-> foot (fixed, at -L_shank along the shank). ``robot_frames`` gives one parent -> child
transform per joint for the thesis coordinates of a RobotState (thesis CCW = about -y, see
jimi_msgs/RobotState.msg), through jimi_description.model.thesis_to_model.
"""

from dataclasses import dataclass
import math

from jimi_description.model import thesis_to_model
from jimi_description.params import RobotParams


@dataclass(frozen=True)
class Frame:
    """``parent_T_child``: the child's origin (m) and orientation in the parent frame."""

    parent: str
    child: str
    translation: tuple[float, float, float]  # [m]
    rotation: tuple[float, float, float, float]  # unit quaternion (x, y, z, w)


IDENTITY = (0.0, 0.0, 0.0, 1.0)


def about_minus_y(angle: float) -> tuple[float, float, float, float]:
    """Quaternion of a rotation by ``angle`` (rad) about -y (a thesis CCW rotation)."""
    return (0.0, -math.sin(angle / 2.0), 0.0, math.cos(angle / 2.0))


def robot_frames(
    params: RobotParams,
    theta_shank: float,
    theta_thigh: float,
    theta_body: float,
    foot_x: float,
    foot_z: float,
) -> list[Frame]:
    """The five joint transforms of the URDF for one planar state (angles rad, positions m)."""
    x_h, z_h, th_b, hip, knee = (
        float(v)
        for v in thesis_to_model(theta_shank, theta_thigh, theta_body, foot_x, foot_z, params)
    )
    return [
        Frame('world', 'base_x', (x_h, 0.0, 0.0), IDENTITY),
        Frame('base_x', 'base_z', (0.0, 0.0, z_h), IDENTITY),
        Frame('base_z', 'body', (0.0, 0.0, 0.0), about_minus_y(th_b)),
        Frame('body', 'thigh', (0.0, 0.0, 0.0), about_minus_y(hip)),
        Frame('thigh', 'shank', (0.0, 0.0, -params.thigh.length), about_minus_y(knee)),
        Frame('shank', 'foot', (0.0, 0.0, -params.shank.length), IDENTITY),
    ]
