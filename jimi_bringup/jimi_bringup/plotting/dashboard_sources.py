"""What the dashboard reads from a bag: its topics, their fields, the robot's namespace.

Topics are those of the graph contract (CONTRIBUTING.md), relative to the robot's namespace.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from jimi_bringup.plotting.series import Extractor, field_extractor
from jimi_sim.physics.types import EventKind  # the values of jimi_msgs/ContactEvent kinds

ACTUATORS = ('knee', 'hip')  # thesis order of the legends: knee first
SHORT = {'knee': 'k', 'hip': 'h'}
TOPIC_TRUTH = 'simulator/ground_truth/robot_state'
TOPIC_STATE = 'robot_state'
TOPIC_SIM_ENERGY = 'simulator/ground_truth/energy'
TOPIC_SIM_EVENTS = 'simulator/ground_truth/contact_events'
TOPIC_COMMAND = 'joint_torque_command'
TOPIC_STATUS = 'controller/status'

ROBOT_FIELDS = (
    'theta_shank', 'theta_thigh', 'theta_body', 'foot_x', 'foot_z',
    'theta_shank_rate', 'theta_thigh_rate', 'theta_body_rate', 'foot_x_rate', 'foot_z_rate',
    'knee_angle', 'hip_angle', 'knee_rate', 'hip_rate',
    'p_cx', 'p_cz', 'l_c', 'grf_x', 'grf_z',
)  # fmt: skip
_ACTUATOR_FIELDS = ('rotor_angle', 'rotor_velocity', 'spring_deflection', 'joint_angle')
_ACTUATOR_FIELDS_ALL = (*_ACTUATOR_FIELDS, 'spring_torque', 'bus_voltage')
_STATUS_FIELDS = ('sigma', 'phase', 'knee_torque', 'hip_torque')
_SIM_ENERGY_FIELDS = (
    'kinetic', 'potential', 'spring', 'total', 'balance', 'power_joint_hip', 'power_joint_knee',
)  # fmt: skip
_ESTIMATE_FIELDS = ('joint_torque', 'power_external', 'power_spring')
OPTIONAL_FIELDS = (
    TOPIC_SIM_ENERGY, TOPIC_SIM_EVENTS, 'actuators/knee/estimate', 'actuators/hip/estimate',
)  # fmt: skip
"""Topics of the simulator whose fields are read only where the bag's type has them."""
TOUCHDOWN, LIFTOFF = EventKind.TOUCHDOWN, EventKind.LIFTOFF
_COUNTED_EVENTS = (
    EventKind.TOUCHDOWN, EventKind.LIFTOFF, EventKind.FRICTION_VIOLATION, EventKind.SLIP_START,
    EventKind.SLIP_STOP, EventKind.WALL_COLLISION, EventKind.PUSH, EventKind.BUS_OVERVOLTAGE,
)  # fmt: skip
EVENT_NAMES = {int(kind): kind.name.lower() for kind in _COUNTED_EVENTS}
"""jimi_msgs/ContactEvent kind -> name of its count in the summary stats (``sim.events.*``)."""


def state_topic(name: str) -> str:
    """``actuators/<name>/state``."""
    return f'actuators/{name}/state'


def estimate_topic(name: str) -> str:
    """``actuators/<name>/estimate``."""
    return f'actuators/{name}/estimate'


def torque_by_name(name: str) -> Extractor:
    """The ``torque`` entry named ``name`` of a JointTorqueCommand (NaN when not in it) [N m]."""

    def extract(msg: Any) -> float:
        names = list(msg.name)
        if name not in names or names.index(name) >= len(msg.torque):
            return float('nan')
        return float(msg.torque[names.index(name)])

    return extract


def requests(ns: str) -> dict[str, dict[str, Extractor]]:
    """Extractors of every field the dashboard may read, per topic under namespace `ns`."""

    def cols(fields: tuple[str, ...]) -> dict[str, Extractor]:
        return {f: field_extractor(f) for f in fields}

    req: dict[str, dict[str, Extractor]] = {
        f'{ns}/{TOPIC_TRUTH}': cols(ROBOT_FIELDS),
        f'{ns}/{TOPIC_STATE}': cols(ROBOT_FIELDS),
        f'{ns}/{TOPIC_COMMAND}': {n: torque_by_name(n) for n in ACTUATORS},
        f'{ns}/{TOPIC_STATUS}': cols(_STATUS_FIELDS),
        f'{ns}/{TOPIC_SIM_ENERGY}': cols(_SIM_ENERGY_FIELDS),
        f'{ns}/{TOPIC_SIM_EVENTS}': cols(('kind',)),
    }
    for name in ACTUATORS:
        req[f'{ns}/{state_topic(name)}'] = cols(_ACTUATOR_FIELDS_ALL)
        req[f'{ns}/{estimate_topic(name)}'] = cols(_ESTIMATE_FIELDS)
    return req


ANCHORS = (TOPIC_STATE, TOPIC_TRUTH, state_topic('knee'), state_topic('hip'))


def robot_namespace(namespace: str | None, topics: Iterable[str]) -> str:
    """'/ns' (or '') of the robot's topics: the given one, else found from the bag.

    ``None`` = detect: root if any anchor topic (robot_state, actuator states) is there at the
    root, else the one namespace in which they are; several candidates are an error naming
    them (choose one with ``namespace``).
    """
    if namespace is not None:
        return '/' + namespace.strip('/') if namespace.strip('/') else ''
    names = set(topics)
    if any(f'/{a}' in names for a in ANCHORS):
        return ''
    found = sorted(
        {
            t[: -len(a) - 1]
            for t in names
            for a in ANCHORS
            if t.endswith(f'/{a}') and len(t) > len(a) + 1
        }
    )
    if len(found) > 1:
        raise ValueError(f'the bag has the robot topics in several namespaces {found}: pick one')
    return found[0] if found else ''
