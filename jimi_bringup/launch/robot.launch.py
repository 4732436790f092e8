"""`ros2 launch jimi_bringup robot.launch.py [arg:=value ...]` for a full ROS 2 install.

Thin: it reads the same description as `jimi launch robot` (jimi_bringup/launch/robot.yaml),
with the same arguments, defaults, validation and parameter files; see docs/launch.md.
Needs the `launch` / `launch_ros` packages (not part of this workspace's venv).
"""

from jimi_bringup.launching.ros2_launch import generate_launch_description as _from_yaml


def generate_launch_description():  # noqa: D103 (the ros2 launch entry point)
    return _from_yaml('robot')
