"""Configuration of the simulator core: SimConfig and its parts, validated with named ranges.

Every setting is SI. `SimConfig.validate()` refuses a bad value with a SimConfigError that
names the setting, the value and the allowed range (the node re-uses it for its parameters).
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
import math
from pathlib import Path
from typing import Any

from jimi_sim.errors import SimConfigError

CONFIG_DIR = Path(__file__).resolve().parent.parent.parent / 'config'
"""The source tree's jimi_sim/config folder (named initial states)."""

BACKBOARD_TILT = math.pi / 2.0 - math.acos(37.0 / 140.0)
"""Tilt of the planarizing backboard from the vertical, theta_B ~ 0.267 rad (thesis 7.2)."""

CONTACT_MODELS = ('rigid', 'soft')
ACTUATOR_MODELS = ('ideal', 'hyposea')
HYPOSEA_INPUTS = ('voltage', 'duty')
DYNAMICS_BACKENDS = ('compiled', 'pinocchio')


def check_range(name: str, value: float, low: float, high: float) -> float:
    """Return value as float if low <= value <= high, else raise naming name, value, range."""
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise SimConfigError(f'{name} = {value!r}: expected a finite number') from None
    if not low <= float(value) <= high:
        raise SimConfigError(
            f'{name} = {value} is out of range: allowed [{low:g}, {high:g}]'
        ) from None
    return float(value)


def check_choice(name: str, value: str, allowed: tuple[str, ...]) -> str:
    """Return value if it is one of allowed, else raise naming name, value and the choices."""
    if value not in allowed:
        raise SimConfigError(f'{name} = {value!r}: allowed {list(allowed)}') from None
    return value


@dataclass(frozen=True)
class Box:
    """A terrain step: flat top at `height` [m] for x_min <= x < x_max [m] (world x)."""

    x_min: float
    x_max: float
    height: float


@dataclass(frozen=True)
class TerrainConfig:
    """Flat ground at z = 0 plus optional boxes (steps); the highest box under x wins."""

    boxes: tuple[Box, ...] = ()

    def height(self, x: float) -> float:
        """Terrain height [m] under world x [m]."""
        h = 0.0
        for box in self.boxes:
            if box.x_min <= x < box.x_max and box.height > h:
                h = box.height
        return h

    def validate(self) -> None:
        """Refuse boxes with x_min >= x_max or heights outside [0, 2] m."""
        for k, box in enumerate(self.boxes):
            check_range(f'terrain.boxes[{k}].height', box.height, 0.0, 2.0)
            check_range(f'terrain.boxes[{k}].x_min', box.x_min, -1e3, 1e3)
            check_range(f'terrain.boxes[{k}].x_max', box.x_max, box.x_min + 1e-6, 1e3)


@dataclass(frozen=True)
class SupplyConfig:
    """The motor bus: a battery that can (regeneration=True) or cannot sink current (4.6.4).

    When it cannot, current flowing back from the motors charges the bus capacitance and the
    bus voltage rises above the nominal; an optional bleed resistor discharges it.
    """

    regeneration: bool = True  # True: the battery absorbs regenerated current (V_bus fixed)
    capacitance: float = 2.0e-3  # bus capacitance [F]
    bleed_resistance: float = math.inf  # braking/bleed resistor across the bus [ohm]

    def validate(self) -> None:
        """Refuse a non-positive capacitance or bleed resistance."""
        check_range('supply.capacitance', self.capacitance, 1e-6, 10.0)
        if not self.bleed_resistance > 0.0:
            raise SimConfigError(
                f'supply.bleed_resistance = {self.bleed_resistance}: allowed (0, inf]'
            )


@dataclass(frozen=True)
class SensorConfig:
    """Sensor models (all seeded by SimConfig.seed, each switchable)."""

    enabled: bool = False  # False: every reading is exact ground truth (benchmarks)
    encoder_quantization: bool = True  # quantize rotor and hypocycloid angles
    encoder_counts: int = 0  # counts/rev; 0 = the actuator description's encoder_counts
    current_noise_std: float = 0.02  # motor current noise [A]
    status_rate: float = 1000.0  # board status packets [Hz]
    status_loss: float = 0.0  # probability a status packet is lost [-]
    status_jitter_std: float = 5.0e-5  # status sample time jitter [s]
    vicon_rate: float = 500.0  # Vicon frames [Hz]
    vicon_latency_min: float = 0.005  # [s]
    vicon_latency_max: float = 0.010  # [s]
    vicon_position_noise_std: float = 2.0e-4  # [m]
    vicon_angle_noise_std: float = 2.0e-3  # [rad]
    vicon_loss: float = 0.0  # probability a Vicon frame is lost [-]
    # Per-body occlusion windows: body -> ((t_start, t_end) [s], ...)
    occlusions: dict[str, tuple[tuple[float, float], ...]] = field(default_factory=dict)
    backboard_tilt: float = BACKBOARD_TILT  # robot plane tilt in the Vicon frame [rad] (7.2)
    # where the Vicon frame is: yaw of the backboard's edge about Vicon z [rad], and the world
    # origin in the Vicon frame [m] (what the bridge's frame calibration finds)
    vicon_yaw: float = 0.0
    vicon_origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    # stream the four backboard markers (jimi_hardware.vicon_calibration.Backboard defaults)
    backboard_markers: bool = False

    def validate(self) -> None:
        """Refuse rates, probabilities and noise levels out of range."""
        check_range('sensors.encoder_counts', self.encoder_counts, 0, 1 << 24)
        check_range('sensors.current_noise_std', self.current_noise_std, 0.0, 10.0)
        check_range('sensors.status_rate', self.status_rate, 1.0, 100000.0)
        check_range('sensors.status_loss', self.status_loss, 0.0, 1.0)
        check_range('sensors.status_jitter_std', self.status_jitter_std, 0.0, 1e-3)
        check_range('sensors.vicon_rate', self.vicon_rate, 1.0, 10000.0)
        check_range('sensors.vicon_latency_min', self.vicon_latency_min, 0.0, 1.0)
        check_range(
            'sensors.vicon_latency_max', self.vicon_latency_max, self.vicon_latency_min, 1.0
        )
        check_range('sensors.vicon_position_noise_std', self.vicon_position_noise_std, 0.0, 0.1)
        check_range('sensors.vicon_angle_noise_std', self.vicon_angle_noise_std, 0.0, 0.5)
        check_range('sensors.vicon_loss', self.vicon_loss, 0.0, 1.0)
        check_range('sensors.backboard_tilt', self.backboard_tilt, -1.0, 1.0)
        check_range('sensors.vicon_yaw', self.vicon_yaw, -math.pi, math.pi)
        if len(self.vicon_origin) != 3:
            raise SimConfigError(
                f'sensors.vicon_origin = {self.vicon_origin}: expected 3 values [m]'
            )
        for k, c in enumerate(self.vicon_origin):
            check_range(f'sensors.vicon_origin[{k}]', c, -100.0, 100.0)
        for body, windows in self.occlusions.items():
            for t0, t1 in windows:
                check_range(f'sensors.occlusions[{body}] end', t1, t0, math.inf)


@dataclass(frozen=True)
class HarnessConfig:
    """The bring-up harness (thesis ch. 8: harness, rope, shock cord), off by default.

    Holds the torso where the robot was reset: a rope with a shock cord pulls the torso CoM up
    (tension only, sized so the robot hangs at its reset height), guides hold it horizontally,
    and the harness keeps the torso upright; the leg is free. Forces act on the torso CoM.
    """

    enabled: bool = False
    stiffness: float = 3000.0  # shock cord and guides [N/m]
    damping: float = 150.0  # [N s/m]
    angular_stiffness: float = 300.0  # holding the torso upright [N m/rad]
    angular_damping: float = 20.0  # [N m s/rad]

    def validate(self) -> None:
        """Refuse stiffness and damping out of range."""
        check_range('harness.stiffness', self.stiffness, 10.0, 1e6)
        check_range('harness.damping', self.damping, 0.0, 1e5)
        check_range('harness.angular_stiffness', self.angular_stiffness, 0.0, 1e5)
        check_range('harness.angular_damping', self.angular_damping, 0.0, 1e4)


@dataclass(frozen=True)
class SimConfig:
    """Settings of one simulation (see the package docstring for their meaning)."""

    dt: float = 1.0e-3  # fixed RK4 step [s]
    substeps: int = 1  # RK4 sub-steps per step (input held), for stiff settings
    contact: str = 'rigid'  # 'rigid' (3.34, impact map 3.43) or 'soft' (3.30-3.31)
    actuators: str = 'ideal'  # 'ideal': u = joint torques [N m]; 'hyposea': motor inputs
    hyposea_input: str = 'voltage'  # hyposea u: motor 'voltage' [V] or PWM 'duty' [-1, 1]
    friction_slip: bool = False  # simulate slip outside the cone (else: report only)
    joint_friction: bool = True  # viscous joint friction b_j (3.27-3.29)
    # backboard tilt theta_B of the simulated plane, gravity g cos(tilt) [rad] (7.2); negative:
    # the robot description's plane_tilt
    plane_tilt: float = -1.0
    terrain: TerrainConfig = field(default_factory=TerrainConfig)
    supply: SupplyConfig = field(default_factory=SupplyConfig)
    sensors: SensorConfig = field(default_factory=SensorConfig)
    harness: HarnessConfig = field(default_factory=HarnessConfig)
    seed: int = 0  # seed of every random draw (sensor noise, loss, jitter)
    baumgarte_frequency: float = 10.0  # stance drift stabilization natural frequency [Hz]
    event_time_tolerance: float = 1.0e-14  # root-finding tolerance on event times [s]
    max_events_per_step: int = 8  # beyond: the step ends without events (a ZENO event)
    dry_friction_velocity: float = 1.0e-2  # tanh smoothing of rotor Coulomb friction [rad/s]
    initial_states_file: str = ''  # YAML of named initial states ('' = the shipped one)
    # RK4 derivative: 'compiled' (numba, physics/compiled.py, checked against Pinocchio) or
    # 'pinocchio' (ABA / computeMinverse from Python: the reference, ~4x slower)
    dynamics: str = 'compiled'

    def validate(self) -> None:
        """Check every setting; raise SimConfigError naming the first bad one."""
        check_range('dt', self.dt, 1e-6, 0.02)
        check_range('substeps', self.substeps, 1, 100)
        check_choice('contact', self.contact, CONTACT_MODELS)
        check_choice('actuators', self.actuators, ACTUATOR_MODELS)
        check_choice('hyposea_input', self.hyposea_input, HYPOSEA_INPUTS)
        check_choice('dynamics', self.dynamics, DYNAMICS_BACKENDS)
        check_range('seed', self.seed, 0, 2**63 - 1)
        if check_range('plane_tilt', self.plane_tilt, -1.0, 1.0) < 0.0 and self.plane_tilt != -1.0:
            raise SimConfigError(
                f'plane_tilt = {self.plane_tilt}: allowed [0, 1] rad, or -1 for the robot '
                "description's theta_B"
            )
        check_range('baumgarte_frequency', self.baumgarte_frequency, 0.0, 0.2 / self.dt)
        check_range('event_time_tolerance', self.event_time_tolerance, 1e-16, 1e-6)
        check_range('max_events_per_step', self.max_events_per_step, 2, 1000)
        check_range('dry_friction_velocity', self.dry_friction_velocity, 1e-6, 10.0)
        self.terrain.validate()
        self.supply.validate()
        self.sensors.validate()
        self.harness.validate()

    @classmethod
    def from_dict(cls, raw: dict[str, Any]) -> SimConfig:
        """Build from a flat/nested mapping (YAML or node parameters); unknown keys refused."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(raw) - known)
        if unknown:
            raise SimConfigError(
                f'unknown simulator setting(s) {unknown}; allowed {sorted(known)}'
            )
        values = dict(raw)
        if isinstance(values.get('terrain'), dict):
            boxes = tuple(Box(**b) for b in values['terrain'].get('boxes', ()))
            values['terrain'] = TerrainConfig(boxes)
        if isinstance(values.get('supply'), dict):
            values['supply'] = SupplyConfig(**values['supply'])
        if isinstance(values.get('sensors'), dict):
            values['sensors'] = SensorConfig(**values['sensors'])
        if isinstance(values.get('harness'), dict):
            values['harness'] = HarnessConfig(**values['harness'])
        config = cls(**values)
        config.validate()
        return config
