"""Parameters of the jimi_estimator nodes: their tables, declaration, and the settings built.

Every parameter is read-only; a ranged one carries its range in its ParameterDescriptor. The
cores validate the values again (StateConfig, FilterConfig), so a value set by a YAML file
that bypasses the descriptor's range is still refused with its allowed range.
"""

from __future__ import annotations

from typing import Any, NamedTuple

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.node import Node

from jimi_common import topics
from jimi_description.params import HypoSeaParams, RobotParams, load_robot
from jimi_estimator.errors import EstimatorParameterError
from jimi_estimator.filters import FilterConfig
from jimi_estimator.hyposea_ekf import FILTER_BACKENDS
from jimi_estimator.params_io import load_actuators
from jimi_estimator.robot_state import StateConfig

Ranged = dict[str, tuple[Any, Any, Any, str]]  # name: (default, low, high, description)

ROBOT_STATE_DOUBLES: Ranged = {
    'rate': (500.0, 1.0, 5000.0, 'robot_state publication rate [Hz]'),
    'pose_timeout': (0.03, 1e-4, 10.0, 'a body pose older than this is stale [s]'),
    'joints_timeout': (0.02, 1e-4, 10.0, 'joint angles older than this are stale [s]'),
    'switch_time_constant': (0.1, 1e-4, 10.0, 'decay of the body-switch offset [s]'),
    'position_std': (5e-4, 1e-7, 1.0, 'Vicon position noise [m]'),
    'angle_std': (2e-3, 1e-7, 1.0, 'Vicon angle noise [rad]'),
    'accel_std': (
        2.0,
        1e-3,
        1e5,
        'kinematic model: base white-acceleration noise [m/s^2, rad/s^2]',
    ),
    'contact_height': (0.002, 0.0, 1.0, 'touchdown: foot height below [m]'),
    'contact_speed': (0.3, 0.0, 100.0, 'touchdown: the foot does not rise faster than [m/s]'),
    'touchdown_speed': (
        0.1,
        0.0,
        100.0,
        'touchdown: foot coming down faster than, or pushing [m/s]',
    ),
    'liftoff_height': (0.008, 0.0, 1.0, 'lift-off: Vicon foot height above (no torques) [m]'),
    'liftoff_force': (1.0, -1e4, 1e4, 'lift-off: torque-implied vertical contact force below [N]'),
    'contact_force': (20.0, -1e4, 1e4, 'lift-off by force only once above this in the stance [N]'),
    'momentum_std': (0.5, 1e-6, 1e4, 'flight model error of the centroidal momentum [N, N m]'),
    'grf_std': (300.0, 1e-3, 1e6, 'stance: unknown ground force as white noise [N]'),
    'impulse_std': (5.0, 0.0, 1e4, 'touchdown impulse through the foot [N s]'),
    'foot_speed_std': (0.01, 1e-5, 10.0, 'stance: zero foot velocity pseudo-measurement [m/s]'),
    'pose_std': (0.02, 0.0, 100.0, 'base pose random walk beside the momentum [m/sqrt(s)]'),
    'external_force_std': (20.0, 0.0, 1e5, 'random walk of a force besides the foot [N/sqrt(s)]'),
    'joint_accel_std': (
        10.0,  # the driver's joint rates differentiate 8192-count encoders (StateConfig)
        0.0,
        1e6,
        'joint rates from a Kalman filter of the angles with this white acceleration '
        '[rad/s^2/sqrt(Hz)]; 0 = the rates of joint_states',
    ),
    'min_flight': (0.02, 0.0, 1.0, 'no touchdown this soon after a lift-off (foot not below) [s]'),
}
ROBOT_STATE_INTEGERS: Ranged = {
    'contact_samples': (2, 1, 1000, 'joint samples that confirm a contact change [-]'),
}
HYPOSEA_DOUBLES: Ranged = {
    'current_std': (0.05, 1e-6, 10.0, 'motor current sensor noise [A]'),
    'tau_ext_rate_std': (1000.0, 1e-3, 1e6, 'random walk of the external torque [N m/sqrt(s)]'),
    'max_gap': (0.05, 1e-4, 10.0, 'a longer gap between samples re-initializes the filter [s]'),
    'load_inertia': (0.0, 0.0, 100.0, 'joint-side link inertia added to I_j [kg m^2]'),
    'tracker_time_constant': (10.0, 0.01, 1e6, 'forgetting time constant of R_m tracking [s]'),
}


class RobotStateSettings(NamedTuple):
    """The robot_state_estimator's parameters."""

    params: RobotParams  # of the `robot` parameter (a robot name or YAML path)
    joint_source: str  # 'joint_states' or 'actuators'
    rate: float  # robot_state publication rate [Hz]
    config: StateConfig


class HypoSeaSettings(NamedTuple):
    """The hyposea_estimator's parameters."""

    names: list[str]  # the `actuators` parameter
    actuators: dict[str, HypoSeaParams]  # of the robot (or the `params_file`), by name
    backend: str  # EKF implementation (hyposea_ekf.FILTER_BACKENDS)
    track: bool  # track R_m online
    tracker_time_constant: float  # [s]
    config: FilterConfig


def declare_read_only(node: Node, name: str, default: Any, text: str) -> Any:
    """Declare a read-only parameter without a range; returns its value."""
    desc = ParameterDescriptor(description=text, read_only=True)
    return node.declare_parameter(name, default, desc).value


def declare_ranged(node: Node, doubles: Ranged, integers: Ranged | None = None) -> dict[str, Any]:
    """Declare read-only doubles, then integers, each with its closed range; name -> value."""
    values: dict[str, Any] = {}
    for key, (default, low, high, text) in doubles.items():
        rng = FloatingPointRange(from_value=low, to_value=high, step=0.0)
        desc = ParameterDescriptor(description=text, floating_point_range=[rng], read_only=True)
        values[key] = float(node.declare_parameter(key, default, desc).value)
    for key, (default, low, high, text) in (integers or {}).items():
        irng = IntegerRange(from_value=low, to_value=high, step=1)
        desc = ParameterDescriptor(description=text, integer_range=[irng], read_only=True)
        values[key] = int(node.declare_parameter(key, default, desc).value)
    return values


def robot_state_settings(node: Node) -> RobotStateSettings:
    """Declare the robot_state_estimator's parameters, load its robot; checks joint_source."""
    robot = declare_read_only(node, 'robot', 'as_built', 'robot description')
    joint_source = declare_read_only(
        node, 'joint_source', topics.JOINT_STATES, 'joint_states or actuators'
    )
    values = declare_ranged(node, ROBOT_STATE_DOUBLES, ROBOT_STATE_INTEGERS)
    base_model = declare_read_only(
        node,
        'base_model',
        'momentum',
        'momentum (centroidal EKF with the foot constraint) or kinematic '
        '(constant-velocity filter per base coordinate)',
    )
    backend = declare_read_only(
        node,
        'backend',
        'compiled',
        'rigid-body and EKF evaluation: compiled (numba) or pinocchio (the reference)',
    )
    if joint_source not in ('joint_states', 'actuators'):
        raise EstimatorParameterError(
            f'joint_source = {joint_source!r}: allowed joint_states, actuators'
        )
    params_file = declare_read_only(node, 'params_file', '', '`jimi sysid` YAML or ""')
    rate = values.pop('rate')
    params = load_robot(robot, str(params_file))
    config = StateConfig(base_model=str(base_model), backend=str(backend), **values)
    return RobotStateSettings(params, joint_source, rate, config)


def hyposea_settings(node: Node) -> HypoSeaSettings:
    """Declare the hyposea_estimator's parameters, load its actuators; checks the names."""
    names = declare_read_only(node, 'actuators', ['hip', 'knee'], 'actuator names')
    robot = declare_read_only(node, 'robot', 'as_built', 'robot description')
    params_file = declare_read_only(node, 'params_file', '', '`jimi sysid` YAML or ""')
    kind = declare_read_only(node, 'filter', 'ekf', 'ekf or ukf')
    backend = declare_read_only(
        node,
        'backend',
        'compiled',
        f'EKF implementation: {" or ".join(FILTER_BACKENDS)} (the '
        'reference; the UKF is always filterpy)',
    )
    track = declare_read_only(node, 'track_resistance', True, 'track R_m online')
    values = declare_ranged(node, HYPOSEA_DOUBLES)
    tc = values.pop('tracker_time_constant')
    config = FilterConfig(
        kind=str(kind),
        current_std=values['current_std'],
        tau_ext_rate_std=values['tau_ext_rate_std'],
        max_gap=values['max_gap'],
        load_inertia=values['load_inertia'],
    )
    actuators = load_actuators(str(robot), str(params_file))
    if backend not in FILTER_BACKENDS:
        raise EstimatorParameterError(f'backend = {backend!r}: allowed {list(FILTER_BACKENDS)}')
    for name in names:
        if name not in actuators:
            raise EstimatorParameterError(
                f'actuators = {list(names)}: {name!r} not in {robot} ({sorted(actuators)})'
            )
    return HypoSeaSettings(names, actuators, str(backend), track, tc, config)
