"""URDF export of planar JIMI, so viewers (RViz, meshcat, ...) can draw the robot.

The planar base (x, z, pitch) of jimi_description.model becomes a chain of three joints through
two massless links: world -> base_x (prismatic x) -> base_z (prismatic z) -> body (revolute about
-y, 'base_pitch'); then hip and knee (revolute about -y) and a fixed 'foot' frame. Reloaded in
Pinocchio the chain has the same configuration q = [x_h, z_h, theta_b, hip, knee] and the same
dynamics as `build_model` (tested). Geometry: a cylinder per link between its joints, a sphere
at the foot. SI units.
"""

from __future__ import annotations

from pathlib import Path
from xml.sax.saxutils import escape

from jimi_description.params import LinkParams, RobotParams

AXIS = '0 -1 0'  # thesis CCW = rotation about world -y (jimi_msgs/RobotState)
RADIUS = 0.03  # drawn link radius [m]


def _inertial(link: LinkParams, com_z: float) -> str:
    i = link.inertia
    return (
        f'    <inertial>\n'
        f'      <origin xyz="0 0 {com_z:.9g}" rpy="0 0 0"/>\n'
        f'      <mass value="{link.mass:.9g}"/>\n'
        f'      <inertia ixx="{i:.9g}" ixy="0" ixz="0" iyy="{i:.9g}" iyz="0" izz="{i:.9g}"/>\n'
        f'    </inertial>\n'
    )


def _visual(length: float, center_z: float, color: str) -> str:
    return (
        f'    <visual>\n'
        f'      <origin xyz="0 0 {center_z:.9g}" rpy="0 0 0"/>\n'
        f'      <geometry><cylinder radius="{RADIUS}" length="{length:.9g}"/></geometry>\n'
        f'      <material name="{color}"/>\n'
        f'    </visual>\n'
    )


def _joint(name: str, kind: str, parent: str, child: str, z: float, axis: str, limit: str) -> str:
    return (
        f'  <joint name="{name}" type="{kind}">\n'
        f'    <parent link="{parent}"/>\n'
        f'    <child link="{child}"/>\n'
        f'    <origin xyz="0 0 {z:.9g}" rpy="0 0 0"/>\n'
        f'    <axis xyz="{axis}"/>\n'
        f'    {limit}\n'
        f'  </joint>\n'
    )


def to_urdf(params: RobotParams, effort: float = 100.0, velocity: float = 10.6) -> str:
    """The URDF text of the robot; joint effort [N m] and velocity [rad/s] limits for viewers."""
    body, thigh, shank = params.body, params.thigh, params.shank
    big = '<limit lower="-1000" upper="1000" effort="10000" velocity="100"/>'
    rev = '<limit lower="-3.14159" upper="3.14159" effort="{e}" velocity="{v}"/>'
    act = rev.format(e=f'{effort:.6g}', v=f'{velocity:.6g}')
    free = rev.format(e='0', v='100')
    parts = [
        '<?xml version="1.0"?>\n',
        f'<robot name="jimi_{escape(params.name)}">\n',
        '  <material name="body"><color rgba="0.2 0.3 0.8 1"/></material>\n',
        '  <material name="leg"><color rgba="0.8 0.4 0.1 1"/></material>\n',
        '  <link name="world"/>\n',
        '  <link name="base_x"/>\n',
        '  <link name="base_z"/>\n',
        '  <link name="body">\n',
        _inertial(body, body.a),
        _visual(body.length, body.length / 2.0, 'body'),
        '  </link>\n',
        '  <link name="thigh">\n',
        _inertial(thigh, -thigh.b),
        _visual(thigh.length, -thigh.length / 2.0, 'leg'),
        '  </link>\n',
        '  <link name="shank">\n',
        _inertial(shank, -shank.b),
        _visual(shank.length, -shank.length / 2.0, 'leg'),
        '  </link>\n',
        '  <link name="foot">\n',
        '    <visual><geometry><sphere radius="0.03"/></geometry>'
        '<material name="leg"/></visual>\n',
        '  </link>\n',
        _joint('base_x', 'prismatic', 'world', 'base_x', 0.0, '1 0 0', big),
        _joint('base_z', 'prismatic', 'base_x', 'base_z', 0.0, '0 0 1', big),
        _joint('base_pitch', 'revolute', 'base_z', 'body', 0.0, AXIS, free),
        _joint('hip', 'revolute', 'body', 'thigh', 0.0, AXIS, act),
        _joint('knee', 'revolute', 'thigh', 'shank', -thigh.length, AXIS, act),
        '  <joint name="foot_joint" type="fixed">\n'
        '    <parent link="shank"/>\n'
        '    <child link="foot"/>\n'
        f'    <origin xyz="0 0 {-shank.length:.9g}" rpy="0 0 0"/>\n'
        '  </joint>\n',
        '</robot>\n',
    ]
    return ''.join(parts)


def write_urdf(params: RobotParams, path: str | Path) -> Path:
    """Write the URDF to `path` and return it."""
    out = Path(path)
    out.write_text(to_urdf(params))
    return out


def main(argv: list[str] | None = None) -> int:
    """Print the URDF: `python -m jimi_description.urdf [design|as_built|file.yaml]`."""
    import sys

    from jimi_description.params import load_robot

    args = sys.argv[1:] if argv is None else argv
    sys.stdout.write(to_urdf(load_robot(args[0] if args else 'design')))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
