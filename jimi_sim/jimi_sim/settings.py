"""The simulator node's parameters: table (default, description, range) and -> SimConfig.

Pure (no rclpy): `jimi_common.params.declare` turns the table into ParameterDescriptors, and
`sim_config(values)` builds the validated SimConfig, so a bad value is refused by the core
with the parameter's name, value and allowed range.
"""

from __future__ import annotations

from typing import Any

from jimi_sim.errors import SimConfigError
from jimi_sim.physics.config import (
    BACKBOARD_TILT,
    Box,
    HarnessConfig,
    SensorConfig,
    SimConfig,
    SupplyConfig,
    TerrainConfig,
    check_choice,
    check_range,
)
from jimi_sim.physics.sensors import VICON_BODIES

Spec = tuple[Any, str, tuple[float, float] | None, bool]
"""(default, description with unit, (low, high) or None, read_only)."""

PARAMETERS: dict[str, Spec] = {
    'robot': ('design', "robot description: 'design', 'as_built' or a YAML path", None, True),
    'initial_state': ('standing', 'named initial state (jimi_sim/config)', None, False),
    'dt': (1e-3, 'RK4 step [s]', (1e-5, 0.01), True),
    'substeps': (1, 'RK4 sub-steps per step (stiff settings, soft ground) [-]', (1, 100), True),
    'contact': ('rigid', "ground model: 'rigid' (3.34) or 'soft' (3.30-3.31)", None, True),
    'actuators': ('hyposea', "'hyposea' (electromechanical) or 'ideal' (torque)", None, True),
    'dynamics': (
        'compiled',
        "RK4 derivative: 'compiled' (numba) or 'pinocchio' (the reference, ~10x slower)",
        None,
        True,
    ),
    'friction_slip': (False, 'simulate slip outside the friction cone', None, True),
    'joint_friction': (True, 'viscous joint friction b_j (3.27-3.29)', None, True),
    'plane_tilt': (
        -1.0,
        "simulated backboard tilt theta_B, gravity g cos(tilt) [rad]; -1: the robot's",
        (-1.0, 1.0),
        True,
    ),
    'harness': (
        False,
        'hang the robot in the bring-up harness where it is reset (ch. 8; initial_state hung)',
        None,
        True,
    ),
    'harness_stiffness': (3000.0, 'harness shock cord and guides [N/m]', (10.0, 1e6), True),
    'harness_damping': (150.0, 'harness damping [N s/m]', (0.0, 1e5), True),
    'regeneration': (True, 'the bus can sink regenerated current (4.6.4)', None, True),
    'bus_capacitance': (
        2e-3,
        'bus capacitance when it cannot sink current [F]',
        (1e-6, 10.0),
        True,
    ),
    'terrain_boxes': (
        [0.0],
        'steps: flat list x_min, x_max, height [m] ...; [0.0] = flat',
        None,
        True,
    ),
    'sensors': (True, 'sensor models on (quantization, noise, loss, latency)', None, True),
    'status_rate': (1000.0, 'board status rate [Hz]', (1.0, 10000.0), True),
    'status_loss': (0.0, 'status packet loss probability [-]', (0.0, 1.0), True),
    'status_jitter_std': (5e-5, 'status sample time jitter [s]', (0.0, 1e-3), True),
    'current_noise_std': (0.02, 'motor current noise [A]', (0.0, 10.0), True),
    'vicon_rate': (500.0, 'Vicon frame rate [Hz]', (1.0, 10000.0), True),
    'vicon_latency_min': (0.005, 'Vicon latency lower bound [s]', (0.0, 1.0), True),
    'vicon_latency_max': (0.010, 'Vicon latency upper bound [s]', (0.0, 1.0), True),
    'vicon_loss': (0.0, 'Vicon frame loss probability [-]', (0.0, 1.0), True),
    'vicon_position_noise_std': (2e-4, 'Vicon position noise [m]', (0.0, 0.1), True),
    'vicon_angle_noise_std': (2e-3, 'Vicon angle noise [rad]', (0.0, 0.5), True),
    'vicon_occlusions': (
        [''],
        "occlusion windows 'body:t_start:t_end' [s] ([''] = none)",
        None,
        True,
    ),
    'backboard_tilt': (
        BACKBOARD_TILT,
        'robot plane tilt in the Vicon frame [rad] (7.2)',
        (-1.0, 1.0),
        True,
    ),
    'vicon_yaw': (0.0, "backboard edge's yaw about Vicon z [rad]", (-3.1416, 3.1416), True),
    'vicon_origin': ([0.0, 0.0, 0.0], 'world origin in the Vicon frame [m]', None, True),
    'backboard_markers': (
        False,
        'stream the four backboard markers (Vicon frame calibration)',
        None,
        True,
    ),
    'seed': (0, 'seed of every random draw [-]', (0, 2**31 - 1), True),
    'real_time_factor': (
        1.0,
        'sim seconds per wall second; 0 = as fast as possible [-]',
        (0.0, 1000.0),
        False,
    ),
    'lockstep': (
        False,
        'wait after each step until the graph answered it (jimi_sim/lockstep.py); '
        'real_time_factor stays the upper bound',
        None,
        True,
    ),
    # The two lags bound the DDS chain's delay (state -> torque applied) to 3 ms, the margin
    # the controller hops with in-process (scenarios --delay 3 hops, --delay 4 falls in the
    # first stance); 2 + 4 ms allowed up to 6 ms and an early fall in ~1 start in 6.
    'lockstep_max_lag': (
        0.001,
        'lockstep: joint_torque_command may lag sim time by this much [s]',
        (1e-6, 1.0),
        True,
    ),
    'lockstep_timeout': (
        1.0,
        'lockstep: longest wall-time wait for an answer, then step anyway (counted) [s]',
        (1e-3, 10.0),
        True,
    ),
    'lockstep_follow_torque_command': (
        True,
        'lockstep: also wait for the centroidal controller (joint_torque_command)',
        None,
        True,
    ),
    'lockstep_follow_robot_state': (
        True,
        'lockstep: also wait for robot_state (the state estimator; off with ground_truth_state)',
        None,
        True,
    ),
    'lockstep_state_max_lag': (
        0.002,
        'lockstep: robot_state may lag sim time by this much (the estimator publishes at '
        '500 Hz) [s]',
        (1e-6, 1.0),
        True,
    ),
    'start_paused': (False, 'start paused (use ~/step or ~/pause)', None, True),
    'ground_truth_state': (False, 'also publish robot_state from ground truth', None, True),
    'ground_truth_rate': (1000.0, 'ground truth robot_state rate [Hz]', (1.0, 10000.0), True),
    'energy_rate': (100.0, 'ground truth energy rate [Hz]', (0.1, 10000.0), True),
    'command_timeout': (
        0.05,
        'command older than this -> zero duty [s] (driver semantics)',
        (1e-4, 10.0),
        True,
    ),
    'limit_policy': ('zero', "over-limit setpoint: 'zero' (refuse) or 'clamp'", None, True),
    'armed': (True, 'boards start armed (else call ~/arm)', None, True),
}


# the board emulator's own parameters (besides PARAMETERS)
EMULATOR_PARAMETERS: dict[str, Spec] = {
    'boards_file': (
        'boards_sim.yaml',
        'jimi_driver boards YAML (name in its config or path)',
        None,
        True,
    ),
    'bind_address': ('127.0.0.1', 'address the emulated boards bind', None, True),
    'codec': ('jimi_v1', "the emulated boards' wire format (the driver's codec)", None, True),
    'status_loss': (0.0, 'STATUS packet loss probability per board [-]', (0.0, 1.0), True),
    'vicon': (True, 'also stream Vicon Tracker UDP frames of the same simulation', None, True),
    'vicon_host': ('127.0.0.1', 'Vicon stream destination host', None, True),
    'vicon_port': (51001, 'Vicon stream destination UDP port', (1, 65535), True),
    'truth_rate': (100.0, 'ground truth robot_state rate [Hz]', (0.1, 1000.0), True),
    'calibration_file': (
        '',
        "write the emulated encoders' calibration here before the boards start ('' = do not)",
        None,
        True,
    ),
}


def terrain(flat: list[float]) -> TerrainConfig:
    """TerrainConfig of the flat list [x_min, x_max, height, ...] ([0.0] or [] = flat)."""
    values = [float(v) for v in flat]
    if values in ([], [0.0]):
        return TerrainConfig()
    if len(values) % 3:
        raise SimConfigError(
            f'terrain_boxes = {values}: expected triples x_min, x_max, height [m]'
        ) from None
    boxes = tuple(Box(*values[k : k + 3]) for k in range(0, len(values), 3))
    return TerrainConfig(boxes)


def occlusions(entries: list[str]) -> dict[str, tuple[tuple[float, float], ...]]:
    """Occlusion windows from ['body:t_start:t_end', ...] [s] ('' entries ignored)."""
    windows: dict[str, list[tuple[float, float]]] = {}
    for entry in entries:
        if not entry:
            continue
        parts = entry.split(':')
        try:
            if len(parts) != 3 or parts[0] not in VICON_BODIES:
                raise ValueError
            t0, t1 = float(parts[1]), float(parts[2])
        except ValueError:
            raise SimConfigError(
                f"vicon_occlusions entry {entry!r}: expected 'body:t_start:t_end' with body "
                f'in {list(VICON_BODIES)} and times [s]'
            ) from None
        windows.setdefault(parts[0], []).append((t0, t1))
    return {body: tuple(w) for body, w in windows.items()}


def vicon_origin(values: list[float]) -> tuple[float, float, float]:
    """The `vicon_origin` parameter as a point [m]; refuses another length."""
    if len(values) != 3:
        raise SimConfigError(f'vicon_origin = {values}: expected 3 values [x, y, z] m')
    return (float(values[0]), float(values[1]), float(values[2]))


def sim_config(v: dict[str, Any]) -> SimConfig:
    """The validated SimConfig of the node's parameter values (names as in PARAMETERS)."""
    for name, (_, _, bounds, _) in PARAMETERS.items():
        if bounds is not None and name in v:
            check_range(name, v[name], *bounds)
    check_choice('limit_policy', v['limit_policy'], ('zero', 'clamp'))
    if v['vicon_latency_max'] < v['vicon_latency_min']:
        raise SimConfigError(
            f'vicon_latency_max = {v["vicon_latency_max"]} is out of range: allowed '
            f'[{v["vicon_latency_min"]}, 1] (>= vicon_latency_min)'
        )
    sensors = SensorConfig(
        enabled=bool(v['sensors']),
        status_rate=float(v['status_rate']),
        status_loss=float(v['status_loss']),
        status_jitter_std=float(v['status_jitter_std']),
        current_noise_std=float(v['current_noise_std']),
        vicon_rate=float(v['vicon_rate']),
        vicon_latency_min=float(v['vicon_latency_min']),
        vicon_latency_max=float(v['vicon_latency_max']),
        vicon_loss=float(v['vicon_loss']),
        vicon_position_noise_std=float(v['vicon_position_noise_std']),
        vicon_angle_noise_std=float(v['vicon_angle_noise_std']),
        backboard_tilt=float(v['backboard_tilt']),
        vicon_yaw=float(v['vicon_yaw']),
        vicon_origin=vicon_origin(list(v['vicon_origin'])),
        backboard_markers=bool(v['backboard_markers']),
        occlusions=occlusions(list(v['vicon_occlusions'])),
    )
    config = SimConfig(
        dt=float(v['dt']),
        substeps=int(v['substeps']),
        contact=str(v['contact']),
        actuators=str(v['actuators']),
        dynamics=str(v['dynamics']),
        friction_slip=bool(v['friction_slip']),
        joint_friction=bool(v['joint_friction']),
        plane_tilt=float(v['plane_tilt']),
        terrain=terrain(list(v['terrain_boxes'])),
        harness=HarnessConfig(
            enabled=bool(v['harness']),
            stiffness=float(v['harness_stiffness']),
            damping=float(v['harness_damping']),
        ),
        supply=SupplyConfig(
            regeneration=bool(v['regeneration']), capacitance=float(v['bus_capacitance'])
        ),
        sensors=sensors,
        seed=int(v['seed']),
    )
    config.validate()
    return config


def defaults() -> dict[str, Any]:
    """Every parameter at its default."""
    return {name: spec[0] for name, spec in PARAMETERS.items()}
