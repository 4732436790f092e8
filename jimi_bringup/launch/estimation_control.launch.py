"""`ros2 launch jimi_bringup estimation_control.launch.py [arg:=value ...]` (full ROS 2).

Thin: it reads the same description as `jimi launch estimation_control`
(jimi_bringup/launch/estimation_control.yaml), with the same arguments, defaults, validation
and parameter files; see docs/launch.md.
Needs the `launch` / `launch_ros` packages (not part of this workspace's venv).
"""

from jimi_bringup.launching.ros2_launch import generate_launch_description as _from_yaml


def generate_launch_description():  # noqa: D103 (the ros2 launch entry point)
    return _from_yaml('estimation_control')
