"""The Foxglove frames of planar JIMI: composing them puts every joint where the thesis'
kinematics (3.13-3.24, link angles from the vertical, CCW = about -y) puts it."""

import math

from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest

from jimi_bringup.launching.robot_frames import about_minus_y, robot_frames
from jimi_description.params import load_robot

ROBOT = load_robot('design')


def rotation(q: tuple[float, float, float, float]) -> np.ndarray:
    x, y, z, w = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])  # fmt: skip


def world_poses(frames: list) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    poses = {'world': (np.eye(3), np.zeros(3))}
    for f in frames:
        r_parent, p_parent = poses[f.parent]
        poses[f.child] = (r_parent @ rotation(f.rotation), p_parent + r_parent @ f.translation)
    return poses


def test_rotation_about_minus_y_is_thesis_ccw() -> None:
    # A thesis CCW quarter turn takes the upward vertical to the thesis -x (backwards).
    up = np.array([0.0, 0.0, 1.0])
    assert rotation(about_minus_y(math.pi / 2)) @ up == pytest.approx([-1.0, 0.0, 0.0])


angles = st.floats(-1.2, 1.2)


@settings(max_examples=50, deadline=None)
@given(angles, angles, angles, st.floats(-2.0, 2.0), st.floats(0.0, 1.0))
def test_frames_put_foot_knee_and_hip_where_the_thesis_kinematics_does(
    th_s: float, th_t: float, th_b: float, x_f: float, z_f: float
) -> None:
    poses = world_poses(robot_frames(ROBOT, th_s, th_t, th_b, x_f, z_f))
    ls, lt = ROBOT.shank.length, ROBOT.thigh.length
    knee = np.array([x_f - ls * math.sin(th_s), 0.0, z_f + ls * math.cos(th_s)])
    hip = knee + np.array([-lt * math.sin(th_t), 0.0, lt * math.cos(th_t)])
    assert poses['foot'][1] == pytest.approx([x_f, 0.0, z_f], abs=1e-9)
    assert poses['shank'][1] == pytest.approx(knee, abs=1e-9)
    assert poses['body'][1] == pytest.approx(hip, abs=1e-9)
    # Each link's frame is turned by its own absolute thesis angle.
    for link, theta in (('shank', th_s), ('thigh', th_t), ('body', th_b)):
        assert poses[link][0] == pytest.approx(rotation(about_minus_y(theta)), abs=1e-9)
