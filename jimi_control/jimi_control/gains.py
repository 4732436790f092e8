"""Controller parameters: thesis Table 5.1 defaults plus the suite's extensions, with ranges.

`PARAMETERS` is the single table the node declares ROS parameters from (description, unit,
range, read-only flag) and `ControlGains.from_dict` re-validates against it, so a bad value is
refused with the parameter's name, the value and the allowed range, whoever set it.
`ControlGains` is frozen: a re-tune builds a new instance and the controller swaps it in one
assignment (atomic for the control loop).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields, replace
import math
from typing import Any

from jimi_control.errors import ControlParameterError


@dataclass(frozen=True)
class ParameterSpec:
    """One tunable parameter: default, closed range [low, high], unit and meaning."""

    default: float
    low: float
    high: float
    unit: str
    description: str
    read_only: bool = False


PARAMETERS: dict[str, ParameterSpec] = {
    # --- Table 5.1 (thesis) ---
    'stance_time': ParameterSpec(0.2, 0.05, 1.0, 's', 'T_Sd: desired stance time (Table 5.1)'),
    'flight_time': ParameterSpec(
        0.25, 0.05, 1.0, 's', 'T_Fd: desired flight time, used when (5.14) has no root'
    ),
    'K_cP': ParameterSpec(
        50.0, 0.0, 2000.0, 'N m/rad', 'K_cP: centroidal angle gain of (5.9) (Table 5.1)'
    ),
    'K_cD': ParameterSpec(
        25.0, 0.0, 1000.0, '1/s', 'K_cD: centroidal angular momentum gain of (5.9) (Table 5.1)'
    ),
    'K_R': ParameterSpec(
        3800.0, 100.0, 100000.0, 'N/m', 'K_R: virtual rocket spring stiffness (5.8)'
    ),
    'h_R': ParameterSpec(
        0.03,
        0.0,
        0.6,
        'm',
        'h_R: initial rocket rise per stance (5.7), then adapted to apex_height (Table 5.1: '
        '0.1, which here gives ~0.3 m first hops)',
    ),
    'first_stance_rise_scale': ParameterSpec(
        0.0,
        0.0,
        1.0,
        '-',
        'rocket rise of the first stance after arming, as a fraction of h_R (0: the drop is '
        'only caught; the knee no longer saturates there, delay margin 3 -> 5 ms)',
    ),
    'K_lP': ParameterSpec(300.0, 0.0, 5000.0, '1/s^2', 'K_lP: flight leg length P gain'),
    'K_lD': ParameterSpec(30.0, 0.0, 500.0, '1/s', 'K_lD: flight leg length D gain'),
    'K_thlP': ParameterSpec(300.0, 0.0, 5000.0, '1/s^2', 'K_thetalP: flight leg angle P gain'),
    'K_thlD': ParameterSpec(30.0, 0.0, 500.0, '1/s', 'K_thetalD: flight leg angle D gain'),
    'flight_damping': ParameterSpec(
        1e-3,
        0.0,
        100.0,
        '(m/s^2)^2/(N m)^2',
        'damping of the least-squares flight inverse dynamics (5.3): near the straight leg it '
        'bounds the torques the leg-length error asks for (HypoSEA: ~5)',
    ),
    'flight_joint_kp': ParameterSpec(
        0.0,
        0.0,
        2000.0,
        'N m/rad',
        'joint-space flight (0 = off, task-space inverse dynamics (5.3)): PD on the joint '
        'angles that place the leg on the swing reference by IK on a fixed knee branch',
    ),
    'flight_joint_kd': ParameterSpec(
        0.0, 0.0, 100.0, 'N m s/rad', 'joint-space flight: D gain on the joint rates'
    ),
    'flight_ik_max_length': ParameterSpec(
        0.72, 0.4, 0.8, 'm', 'joint-space flight: the IK target leg length is at most this'
    ),
    'flight_knee_sign': ParameterSpec(
        0.0, -1.0, 1.0, '-', 'joint-space flight knee branch: +-1, or 0 = the sign at arming'
    ),
    # --- centroidal angle (5.11) ---
    'K_lb': ParameterSpec(
        1.0, 0.0, 10.0, '-', 'K_lb of (5.11): weight of the body angle in theta_c (~I_c/I_b)'
    ),
    'K_leg': ParameterSpec(
        0.0, 0.0, 2.0, '-', 'weight of the virtual leg angle in theta_c (5.11 uses 1)'
    ),
    'body_angle_target': ParameterSpec(
        0.0, -0.6, 0.6, 'rad', 'theta_bd of (5.11): body lean offset, thesis CCW positive'
    ),
    # --- leg swing and foot placement (5.12-5.22 + Raibert) ---
    'leg_length_touchdown': ParameterSpec(
        0.68, 0.3, 0.8, 'm', 'desired virtual leg length (CoM to foot) at touch-down'
    ),
    'leg_retraction': ParameterSpec(
        0.08, 0.0, 0.3, 'm', 'mid-flight leg retraction (2nd harmonic of the swing)'
    ),
    'leg_length_max': ParameterSpec(
        0.74, 0.4, 0.9, 'm', 'stance ends (lift-off requested) beyond this virtual leg length'
    ),
    'raibert_gain': ParameterSpec(
        0.1, 0.0, 0.5, 's', 'foot placement gain on the speed error (Raibert)'
    ),
    'raibert_integral': ParameterSpec(
        0.01, 0.0, 0.5, 's', 'per-hop integral gain of the foot placement on the hop speed error'
    ),
    'swing_lead': ParameterSpec(
        0.0,
        0.0,
        1.0,
        's/m',
        'the swing reaches its touch-down target early, by this share of the predicted '
        'flight per m/s of commanded speed (at least half the flight is left; 0 = at touch-down)',
    ),
    'landing_hold': ParameterSpec(
        0.0,
        0.0,
        0.05,
        's',
        'the landing torques replace the swing when the touch-down is due within this '
        'time (0 = two control periods; a series-elastic leg needs longer, docs/CONTROL.md)',
    ),
    'max_leg_angle': ParameterSpec(
        0.5, 0.05, 1.2, 'rad', 'limit of the touch-down virtual leg angle from the vertical'
    ),
    'speed_limit': ParameterSpec(1.5, 0.0, 3.0, 'm/s', 'commanded forward speed is clamped here'),
    'apex_height': ParameterSpec(
        0.10, 0.02, 0.30, 'm', 'default apex command: CoM rise above its lift-off height'
    ),
    'apex_gain': ParameterSpec(
        0.12, 0.0, 2.0, '-', 'hop-to-hop integral adaptation of h_R on the apex height error'
    ),
    'apex_kp': ParameterSpec(
        0.25, 0.0, 2.0, '-', 'proportional term of h_R on the last apex height error'
    ),
    # --- stance QP ---
    'friction_scale': ParameterSpec(
        0.7, 0.05, 1.0, '-', 'the QP uses mu_ctrl = friction_scale * mu (robot YAML)'
    ),
    'cone_ramp_force': ParameterSpec(
        60.0,
        0.0,
        1000.0,
        'N',
        'below this F_zd the QP cone narrows (mu F_zd / ramp): light '
        'contact at touch-down and lift-off carries little horizontal force',
    ),
    'liftoff_taper_force': ParameterSpec(
        0.0,
        0.0,
        2000.0,
        'N',
        'push-off (CoM rising): the QP cone narrows from full at this F_zd to zero at '
        'liftoff_taper_end_force, so F_x is gone before the foot unloads (0 = off; on '
        'HypoSEAs with liftoff_hip_hold it removes the lift-off slides, docs/CONTROL.md)',
    ),
    'liftoff_taper_end_force': ParameterSpec(
        0.0, 0.0, 2000.0, 'N', 'F_zd at which the push-off taper reaches F_x = 0'
    ),
    'liftoff_hip_hold': ParameterSpec(
        0.0,
        0.0,
        0.05,
        's',
        'after lift-off is requested the hip keeps its last stance torque while the knee '
        'starts the swing, until the estimated F_z is 0 or this long (0 = off)',
    ),
    'unload_until_liftoff': ParameterSpec(
        0.0,
        0.0,
        1.0,
        '-',
        '1: after the lift-off condition keep the stance law at F_zd = 0 '
        'until the foot is seen to leave; 0: swing at once (pushes a light foot sideways)',
    ),
    'unload_time': ParameterSpec(
        0.02, 0.0, 0.2, 's', 'longest unloading before the swing starts anyway'
    ),
    'min_stance_force': ParameterSpec(
        20.0,
        0.0,
        200.0,
        'N',
        'F_zd is at least this until lift-off is requested (a definite '
        'contact right after touch-down, where the rocket (5.8) starts at 0)',
    ),
    'liftoff_force': ParameterSpec(
        30.0, 0.0, 500.0, 'N', 'rising CoM and F_zd below this -> lift-off requested'
    ),
    'w_grf': ParameterSpec(1.0, 1e-6, 1e6, '1/N^2', 'QP weight on vertical GRF tracking'),
    'w_com_torque': ParameterSpec(2.0, 1e-6, 1e6, '1/(N m)^2', 'QP weight on CoM torque tracking'),
    'w_reg': ParameterSpec(1e-5, 1e-9, 1.0, '-', 'QP regularization on accelerations/torques'),
    'w_torque_rate': ParameterSpec(
        0.0, 0.0, 1e3, '1/(N m)^2', 'QP weight on torque change per step (0 = off; SEA smoothing)'
    ),
    'stance_lookahead': ParameterSpec(
        5e-4,
        0.0,
        2e-3,
        's',
        'the stance QP acts on the state predicted this far ahead (last QP accelerations): '
        'the torque is held for a control period while the GRF moves fast near lift-off',
    ),
    'qp_time_limit': ParameterSpec(
        8e-4, 1e-5, 0.1, 's', 'a QP solve longer than this is late -> fallback torque'
    ),
    'torque_limit': ParameterSpec(
        0.0, 0.0, 500.0, 'N m', 'joint torque limit; 0 = from the HypoSEA capabilities'
    ),
    # --- phase machine ---
    'touchdown_debounce': ParameterSpec(
        1.0, 1.0, 50.0, 'samples', 'consecutive contact samples to declare touch-down'
    ),
    'liftoff_debounce': ParameterSpec(
        3.0, 1.0, 50.0, 'samples', 'consecutive no-contact samples to declare lift-off'
    ),
    'min_phase_time': ParameterSpec(
        0.04, 0.0, 0.5, 's', 'minimum dwell in a phase (anti-chatter)'
    ),
    'contact_force_threshold': ParameterSpec(
        15.0, 0.0, 500.0, 'N', 'vertical GRF above which the foot is taken as loaded'
    ),
    'contact_height_threshold': ParameterSpec(
        0.005, 0.0, 0.1, 'm', 'foot height below which it may be in contact'
    ),
    # --- safety ---
    'state_timeout': ParameterSpec(
        0.02, 1e-3, 1.0, 's', 'robot_state older than this -> safe mode (stale state)'
    ),
    'fall_body_angle': ParameterSpec(
        0.9, 0.1, 3.0, 'rad', '|theta_b| beyond this -> fallen (safe mode, latched)'
    ),
    'fall_com_height': ParameterSpec(
        0.35, 0.0, 1.5, 'm', 'CoM height below this -> fallen (safe mode, latched)'
    ),
    'safe_damping': ParameterSpec(
        2.0, 0.0, 50.0, 'N m s/rad', 'safe torque = -safe_damping * joint rate'
    ),
    'safe_torque_limit': ParameterSpec(10.0, 0.0, 100.0, 'N m', '|safe torque| limit'),
    'rate': ParameterSpec(
        1000.0, 50.0, 5000.0, 'Hz', 'control loop rate (timer period 1/rate)', read_only=True
    ),
}


@dataclass(frozen=True)
class ControlGains:
    """Validated controller parameters (names and units as in `PARAMETERS`)."""

    stance_time: float
    flight_time: float
    K_cP: float
    K_cD: float
    K_R: float
    h_R: float  # noqa: N815 (thesis name)
    first_stance_rise_scale: float
    K_lP: float
    K_lD: float
    K_thlP: float
    K_thlD: float
    flight_damping: float
    flight_joint_kp: float
    flight_joint_kd: float
    flight_ik_max_length: float
    flight_knee_sign: float
    K_lb: float
    K_leg: float
    body_angle_target: float
    leg_length_touchdown: float
    leg_retraction: float
    leg_length_max: float
    raibert_gain: float
    raibert_integral: float
    swing_lead: float
    landing_hold: float
    max_leg_angle: float
    speed_limit: float
    apex_height: float
    apex_gain: float
    apex_kp: float
    friction_scale: float
    cone_ramp_force: float
    liftoff_taper_force: float
    liftoff_taper_end_force: float
    liftoff_hip_hold: float
    liftoff_force: float
    min_stance_force: float
    unload_until_liftoff: float
    unload_time: float
    w_grf: float
    w_com_torque: float
    w_reg: float
    w_torque_rate: float
    stance_lookahead: float
    qp_time_limit: float
    torque_limit: float
    touchdown_debounce: float
    liftoff_debounce: float
    min_phase_time: float
    contact_force_threshold: float
    contact_height_threshold: float
    state_timeout: float
    fall_body_angle: float
    fall_com_height: float
    safe_damping: float
    safe_torque_limit: float
    rate: float

    def __post_init__(self) -> None:
        """Validate every value against its range in `PARAMETERS`."""
        for f in fields(self):
            check(f.name, getattr(self, f.name))
        if self.leg_length_touchdown - self.leg_retraction < 0.2:
            raise ControlParameterError(
                f'leg_retraction = {self.leg_retraction} m leaves a leg shorter than 0.2 m with '
                f'leg_length_touchdown = {self.leg_length_touchdown} m; allowed: '
                f'leg_retraction <= leg_length_touchdown - 0.2'
            ) from None
        if 0.0 < self.liftoff_taper_force <= self.liftoff_taper_end_force:
            raise ControlParameterError(
                f'liftoff_taper_force = {self.liftoff_taper_force} N is not above '
                f'liftoff_taper_end_force = {self.liftoff_taper_end_force} N; allowed: '
                f'0 (off) or liftoff_taper_force > liftoff_taper_end_force'
            ) from None

    @classmethod
    def defaults(cls) -> ControlGains:
        """Table 5.1 and the suite's defaults."""
        return cls(**{name: spec.default for name, spec in PARAMETERS.items()})

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> ControlGains:
        """Defaults overridden by `values`; unknown names are refused."""
        unknown = sorted(set(values) - set(PARAMETERS))
        if unknown:
            raise ControlParameterError(
                f'unknown control parameter(s) {unknown}; known: {sorted(PARAMETERS)}'
            ) from None
        merged = {name: spec.default for name, spec in PARAMETERS.items()}
        merged.update({k: check(k, v) for k, v in values.items()})
        return cls(**merged)

    def with_updates(self, values: dict[str, Any]) -> ControlGains:
        """A new validated instance with some values changed (self is unchanged)."""
        unknown = sorted(set(values) - set(PARAMETERS))
        if unknown:
            raise ControlParameterError(
                f'unknown control parameter(s) {unknown}; known: {sorted(PARAMETERS)}'
            ) from None
        return replace(self, **{k: check(k, v) for k, v in values.items()})

    def as_dict(self) -> dict[str, float]:
        """All values by name."""
        return asdict(self)


def check(name: str, value: Any) -> float:
    """Return float(value) if it is a finite number inside the range of `name`, else raise."""
    spec = PARAMETERS.get(name)
    if spec is None:
        raise ControlParameterError(f'unknown control parameter {name!r}') from None
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ControlParameterError(
            f'{name} = {value!r} is not a number; allowed: [{spec.low}, {spec.high}] {spec.unit}'
        ) from None
    if not math.isfinite(number) or not spec.low <= number <= spec.high:
        raise ControlParameterError(
            f'{name} = {value!r} {spec.unit} is outside the allowed range '
            f'[{spec.low}, {spec.high}] {spec.unit}'
        ) from None
    return number


SEA_GAINS = {
    'torque_limit': 75.0,  # stall torque at 0.95 x 42 V: 0.95 V / R_m K_T G_er [N m]
    'K_lP': 150.0,  # softer swing: the series spring cannot follow 300 / 30
    'K_lD': 20.0,
    'K_thlP': 150.0,
    'K_thlD': 20.0,
    'friction_scale': 0.5,  # margin for the torque tracking error
    # Lift-off leaves the leg nearly straight (l ~ 0.74 m): there the undamped least-squares
    # flight inverse dynamics turns the leg-length error into +-75 N m bang-bang torques the
    # series spring cannot follow, and the knee flips. Damping bounds them (12 -> ~40 hops).
    'flight_damping': 5.0,
    # Joint-space flight: the task-space flight (5.3) through the springs left the leg nearly
    # straight (0.73 m at touch-down), the knee flipped its bend every hop and the push-off
    # needed 15-19 rad/s joints (motor limit ~8). A joint PD to the IK of the swing on one
    # knee branch lands the leg at 0.68 m, knee +1.0 rad, every hop.
    'flight_joint_kp': 100.0,
    'flight_joint_kd': 5.0,
    # A gait inside the actuator envelope: lift-off before the leg is straight, a softer and
    # longer stance, little retraction, a 6 cm apex: joints <= 8 rad/s, torque error ~7 N m.
    'leg_length_max': 0.72,
    'leg_retraction': 0.03,
    'K_R': 2500.0,
    'stance_time': 0.25,
    'apex_height': 0.06,
    # The Raibert gain of the ideal actuators (0.1 s) overcorrects here: a torso CoM 2.7 cm
    # off the model set the hop speed swinging +-0.2 m/s until a fall; at 0.07 random links
    # off by +-10 %, the torso by +-15 % and +-3 cm hop (scenarios.model_error)
    'raibert_gain': 0.07,
    # The series-elastic leg lags its swing: ended at the touch-down, at 0.5 m/s it landed
    # still swinging forward (foot at +1.25 m/s against the body's 0.46) and every impact
    # slid at the cone's edge. Ending it 10 % of the flight early at 0.5 m/s leaves none.
    'swing_lead': 0.2,
    'h_R': 0.015,  # smaller first hops from standing (0.03 overshot to 9 cm; as built fell)
}
"""Overrides used with HypoSEA actuators (the simulator's jimi_sim_hyposea plant)."""


def offline_gains(hyposea: bool = False) -> ControlGains:
    """Defaults, but no real-time deadline on the QP: offline runs are then deterministic.

    (On a loaded machine a 0.8 ms deadline makes some solves 'late' at random, and the
    fallback torque changes the trajectory; bench/control_steps.py measures the timing.)
    With HypoSEA actuators (`hyposea`) the SEA_GAINS overrides apply.
    """
    updates: dict[str, float] = {'qp_time_limit': 0.1}
    if hyposea:
        updates.update(SEA_GAINS)
    return ControlGains.defaults().with_updates(updates)
