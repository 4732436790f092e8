"""The jimi_control nodes' parameters: declared with descriptors and ranges, read once."""

from __future__ import annotations

from dataclasses import dataclass

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node

from jimi_control.errors import ControlError
from jimi_control.gains import PARAMETERS
from jimi_control.hyposea_torque import TorqueGains
from jimi_control.ros_helpers import float_descriptor, int_descriptor

TRIGGERS = ('timer', 'state')
TORQUE_GAINS = {  # name: (default, low, high, description)
    'K_P': (20.0, 0.0, 1000.0, 'rotor torque per deflection error (4.26) [N m/rad]'),
    'K_D': (0.3, 0.0, 100.0, 'rotor torque per deflection rate error (4.26) [N m s/rad]'),
    'K_i': (0.0, 0.0, 1000.0, 'voltage per current error (added to 4.28) [V/A]'),
    'max_current': (0.0, 0.0, 500.0, '|i_md| limit, 0 = actuator max_current [A]'),
    'max_duty': (0.95, 0.0, 1.0, '|duty| limit [-]'),
    'timeout': (0.02, 1e-4, 10.0, 'older torque command or state -> output disabled [s]'),
    'min_rate': (500.0, 0.0, 1e5, 'states handled less often -> output disabled, 0 = off [Hz]'),
}
DERIVATIVE_TEXT = (
    "K_D on the deflection error rate ('error', 4.26) or on the measured deflection rate "
    "only ('measurement': no kick when the torque steps)"
)
BACKENDS_TEXT = (
    'rigid-body evaluation: compiled (jimi_description.planar) or '
    'pinocchio (the reference, ~3x the CPU per step)'
)
TRIGGER_TEXT = (
    'when a control step runs: timer (every 1/rate s) or state (at each robot_state, in its '
    'thread: one wake-up less per period when composed with the state estimator; a slow '
    'timer then keeps safety)'
)


PARAMS_FILE_TEXT = '`jimi sysid` actuator YAML merged over the robot description ("" = none)'


@dataclass(frozen=True)
class ControllerNodeSettings:
    """What the node was started with; `values` are the gains' parameters (gains.PARAMETERS)."""

    robot: str  # jimi_description name or path
    params_file: str  # identified actuator YAML merged over the robot's ('' = none)
    backend: str  # 'compiled' or 'pinocchio'
    trigger: str  # one of TRIGGERS
    status_every: int  # publish controller/status every N steps
    values: dict[str, float]


def declare_controller_parameters(node: Node) -> ControllerNodeSettings:
    """Declare every parameter of the node; ControlError names a trigger that is not allowed."""

    def read_only(name: str, default: str, text: str) -> str:
        descriptor = ParameterDescriptor(description=text, read_only=True)
        return str(node.declare_parameter(name, default, descriptor).value)

    robot = read_only(
        'robot', 'design', 'robot description (jimi_description: design, as_built or a path)'
    )
    params_file = read_only('params_file', '', PARAMS_FILE_TEXT)
    backend = read_only('backend', 'compiled', BACKENDS_TEXT)
    values = {
        name: node.declare_parameter(
            name,
            spec.default,
            float_descriptor(
                f'{spec.description} [{spec.unit}]', spec.low, spec.high, spec.read_only
            ),
        ).value
        for name, spec in PARAMETERS.items()
    }
    trigger = read_only('trigger', 'timer', TRIGGER_TEXT)
    if trigger not in TRIGGERS:
        raise ControlError(f'trigger = {trigger!r}: allowed {list(TRIGGERS)}')
    text = 'publish controller/status every N control steps (1 = every step)'
    status_every = node.declare_parameter(
        'status_every', 10, int_descriptor(text, 1, 1000, True)
    ).value
    return ControllerNodeSettings(robot, params_file, backend, trigger, int(status_every), values)


@dataclass(frozen=True)
class TorqueNodeSettings:
    """What hyposea_torque_controller was started with."""

    robot: str  # jimi_description name or path
    params_file: str  # identified actuator YAML merged over the robot's ('' = none)
    actuators: list[str]  # one torque loop each
    gains: TorqueGains


def declare_torque_parameters(node: Node) -> TorqueNodeSettings:
    """Declare every parameter of hyposea_torque_controller (all read-only)."""
    ro = ParameterDescriptor(read_only=True)  # output: voltage, duty or joint_torque
    robot = node.declare_parameter('robot', 'design', ro).value
    params_file = node.declare_parameter(
        'params_file', '', ParameterDescriptor(description=PARAMS_FILE_TEXT, read_only=True)
    ).value
    names = node.declare_parameter('actuators', ['hip', 'knee'], ro).value
    output = node.declare_parameter('output', 'voltage', ro).value
    derivative = node.declare_parameter(
        'derivative', 'error', ParameterDescriptor(description=DERIVATIVE_TEXT, read_only=True)
    ).value
    values = {
        name: node.declare_parameter(name, default, float_descriptor(text, low, high, True)).value
        for name, (default, low, high, text) in TORQUE_GAINS.items()
    }
    gains = TorqueGains(output=output, derivative=derivative, **values)
    return TorqueNodeSettings(str(robot), str(params_file), list(names), gains)
