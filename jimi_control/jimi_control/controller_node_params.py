"""The centroidal_controller node's parameters: declared with descriptors, read once."""

from __future__ import annotations

from dataclasses import dataclass

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node

from jimi_control.errors import ControlError
from jimi_control.gains import PARAMETERS
from jimi_control.ros_helpers import float_descriptor, int_descriptor

TRIGGERS = ('timer', 'state')
BACKENDS_TEXT = (
    'rigid-body evaluation: compiled (jimi_description.planar) or '
    'pinocchio (the reference, ~3x the CPU per step)'
)
TRIGGER_TEXT = (
    'when a control step runs: timer (every 1/rate s) or state (at each robot_state, in its '
    'thread: one wake-up less per period when composed with the state estimator; a slow '
    'timer then keeps safety)'
)


@dataclass(frozen=True)
class ControllerNodeSettings:
    """What the node was started with; `values` are the gains' parameters (gains.PARAMETERS)."""

    robot: str  # jimi_description name or path
    backend: str  # 'compiled' or 'pinocchio'
    trigger: str  # one of TRIGGERS
    status_every: int  # publish controller/status every N steps
    values: dict[str, float]


def declare_parameters(node: Node) -> ControllerNodeSettings:
    """Declare every parameter of the node; ControlError names a trigger that is not allowed."""

    def read_only(name: str, default: str, text: str) -> str:
        descriptor = ParameterDescriptor(description=text, read_only=True)
        return str(node.declare_parameter(name, default, descriptor).value)

    robot = read_only(
        'robot', 'design', 'robot description (jimi_description: design, as_built or a path)'
    )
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
    return ControllerNodeSettings(robot, backend, trigger, int(status_every), values)
