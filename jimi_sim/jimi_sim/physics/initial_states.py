"""Named initial states (jimi_sim/config/initial_states.yaml) and the state vector they give."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import yaml

from jimi_description.hyposea import rotor_angle as hyposea_rotor_angle
from jimi_description.model import thesis_to_model, thesis_velocity_map
from jimi_description.params import ACTUATOR_NAMES, RobotParams
from jimi_sim.errors import SimConfigError, SimStateError
from jimi_sim.physics.config import CONFIG_DIR, TerrainConfig
from jimi_sim.physics.layout import IACT, IBUS, IQ, IV, NX
from jimi_sim.physics.types import FloatArray, SimState

_POSE_KEYS = ('theta_shank', 'theta_thigh', 'theta_body', 'foot_x')
_RATE_KEYS = (
    'theta_shank_rate',
    'theta_thigh_rate',
    'theta_body_rate',
    'foot_x_rate',
    'foot_z_rate',
)


def load_initial_states(path: str | Path = '') -> dict[str, dict[str, Any]]:
    """The named initial states of a YAML file ('' = jimi_sim/config/initial_states.yaml)."""
    file = Path(path) if path else CONFIG_DIR / 'initial_states.yaml'
    if not path and not file.exists():
        try:
            from ament_index_python.packages import get_package_share_directory

            file = Path(get_package_share_directory('jimi_sim')) / 'config' / file.name
        except (ImportError, LookupError):
            pass
    try:
        raw = yaml.safe_load(file.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise SimConfigError(f'initial_states_file = {str(file)!r}: {exc}') from None
    if not isinstance(raw, dict):
        raise SimConfigError(f'{file}: expected a mapping of state name -> coordinates')
    return raw


def named_state(
    states: dict[str, dict[str, Any]],
    name: str,
    robot: RobotParams,
    terrain: TerrainConfig,
    hyposea: bool,
) -> SimState:
    """The SimState of entry `name`: thesis coordinates (3.2), foot height above the terrain."""
    if name not in states:
        raise SimConfigError(f'initial_state = {name!r}: allowed {sorted(states)}') from None
    raw = states[name]
    try:
        th = [float(raw[k]) for k in _POSE_KEYS]
        fz = float(raw.get('foot_z', 0.0))
        rates = [float(raw.get(k, 0.0)) for k in _RATE_KEYS]
        deflection = float(raw.get('spring_deflection', 0.0))  # [rad]
        contact = str(raw.get('contact', 'flight'))
    except (KeyError, TypeError, ValueError) as exc:
        raise SimConfigError(f'initial state {name!r}: bad or missing key {exc}') from None
    z = fz + terrain.height(th[3])
    q = thesis_to_model(th[0], th[1], th[2], th[3], z, robot)
    T = thesis_velocity_map(robot, q)
    v = np.linalg.solve(T, np.array(rates))
    acts: dict[str, tuple[float, float, float]] = {}
    if hyposea:
        for k, n in enumerate(ACTUATOR_NAMES):
            a = robot.actuators[n]
            th_r = float(hyposea_rotor_angle(q[3 + k], deflection, a))
            acts[n] = (0.0, th_r, a.G_er * a.G_je * float(v[3 + k]))
    return SimState(tuple(q), tuple(v), contact, acts)


def state_vector(
    state: SimState, robot: RobotParams, hyposea: bool, v_nominal: float
) -> FloatArray:
    """The flat state vector (layout.py) of `state`; energy accumulators at zero.

    An actuator the state leaves out starts with zero current, an undeflected spring and the
    rotor turning with its joint; a bus voltage <= 0 means `v_nominal` [V].
    """
    if len(state.q) != 5 or len(state.v) != 5:
        raise SimStateError(f'initial state needs 5 q and 5 v, got {state}')
    x = np.zeros(NX)
    x[IQ] = state.q
    x[IV] = state.v
    for k, name in enumerate(ACTUATOR_NAMES):
        if not hyposea:
            break
        a = robot.actuators[name]
        if name in state.actuators:
            x[IACT[k] : IACT[k] + 3] = state.actuators[name]
        else:
            x[IACT[k] + 1] = float(hyposea_rotor_angle(x[3 + k], 0.0, a))
            x[IACT[k] + 2] = a.G_er * a.G_je * x[8 + k]
    x[IBUS] = state.bus_voltage if state.bus_voltage > 0.0 else v_nominal
    return x
