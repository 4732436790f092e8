"""Robot and actuator parameters of JIMI, loaded from a YAML description and validated.

One YAML file describes one robot: link masses/inertias/lengths (thesis Table 3.1, Fig 3.1),
ground contact and the two HypoSEA actuators (thesis Table 4.1, section 4.7). The simulator,
the controller and the estimator all load the same file; every physical quantity is SI.

Link geometry (thesis Fig 3.1): each link's CoM lies on the line through its two joints, at
distance ``a`` from its joint on the foot side and ``b`` from its joint on the head side. The
shank runs foot -> knee, the thigh knee -> hip, the body hip -> top (``b`` of the body is only its
drawn length above the CoM).
"""

from __future__ import annotations

from dataclasses import MISSING, dataclass, field, fields, replace
import math
from pathlib import Path
from typing import Any

import yaml

from jimi_description.errors import DescriptionError

CONFIG_DIR = Path(__file__).resolve().parent.parent / 'config'
"""The source tree's config folder (the installed share/ copy is found by `config_path`)."""

ACTUATOR_NAMES = ('hip', 'knee')


@dataclass(frozen=True)
class LinkParams:
    """One rigid link of the planar model."""

    mass: float  # [kg]
    inertia: float  # about the CoM, axis normal to the sagittal plane [kg m^2]
    a: float  # CoM distance from the foot-side joint (or the foot) [m]
    b: float  # CoM distance to the head-side joint [m]

    @property
    def length(self) -> float:
        """Joint-to-joint length a + b [m]."""
        return self.a + self.b


@dataclass(frozen=True)
class GroundParams:
    """Ground contact: friction and the optional soft-ground model (3.30-3.31)."""

    friction: float = 0.8  # Coulomb coefficient mu [-]
    stiffness: float = 10000.0  # K_GP [N/m]
    damping: float = 1000.0  # K_GD [N s/m]


@dataclass(frozen=True)
class HypoSeaParams:
    """One HypoSEA actuator (thesis chapter 4, port-Hamiltonian parameters of 6.2.2)."""

    version: str  # 'v1' or 'v2'
    G_er: float  # rotor -> hypocycloid (elastic) gear ratio [-] (4.19)
    G_je: float  # elastic -> joint gear ratio [-] (4.19); v2: 1
    R_m: float  # winding resistance [ohm]
    L_m: float  # winding inductance [H]
    K_T: float  # torque constant = back-EMF constant [N m/A] = [V s/rad]
    I_r: float  # rotor (+ first gear stage) inertia, motor side [kg m^2]
    I_j: float  # joint-side output inertia of the actuator [kg m^2]
    b_r: float  # rotor viscous friction [N m s/rad]
    b_e: float  # viscous friction across the elastic differential [N m s/rad]
    b_j: float  # joint viscous friction [N m s/rad] (the thesis' K_kv, K_hv: 3.27-3.28)
    K_e: float  # linear spring stiffness of the elastic element [N/m]
    l_p: float  # spring pretension [m]
    r: float  # hypocycloid gear radius [m]
    encoder_counts: int  # counts per revolution of the rotor and hypocycloid encoders
    supply_voltage: float  # nominal bus voltage [V]
    max_voltage: float  # board limit on the bus [V] (48 V boards)
    max_current: float  # motor current limit [A]
    max_deflection: float  # usable |theta_e| [rad] (about 2.0, section 4.2.4)
    dry_friction: float = 0.0  # optional Coulomb friction on the rotor [N m]

    def parameter_vector(self) -> dict[str, float]:
        """The identified parameters phi of 6.2.2, by name."""
        return {name: float(getattr(self, name)) for name in PHI_NAMES}


TILT = (0.0, 1.0)  # allowed backboard tilt theta_B [rad]

PHI_NAMES = ('R_m', 'L_m', 'K_T', 'I_r', 'I_j', 'b_r', 'b_e', 'b_j', 'K_e', 'l_p')
"""Names of the HypoSEA model parameters phi (6.2.2), in the order the estimator uses."""


@dataclass(frozen=True)
class RobotParams:
    """The whole robot description."""

    name: str
    gravity: float  # vertical g [m/s^2]
    shank: LinkParams
    thigh: LinkParams
    body: LinkParams
    ground: GroundParams
    actuators: dict[str, HypoSeaParams] = field(default_factory=dict)
    # theta_B [rad]: the planarizing backboard leans back from the vertical by this much (7.2),
    # so the robot's plane sees g cos(theta_B); 0 for a vertical plane
    plane_tilt: float = 0.0

    @property
    def plane_gravity(self) -> float:
        """Gravity in the robot's plane, g cos(theta_B) [m/s^2]: what every planar model uses."""
        return self.gravity * math.cos(self.plane_tilt)

    @property
    def total_mass(self) -> float:
        """Sum of the link masses [kg]."""
        return self.shank.mass + self.thigh.mass + self.body.mass

    def with_scaled_inertia(self, factor: float) -> RobotParams:
        """The same robot with every link mass and inertia scaled (model-error studies)."""

        def scale(link: LinkParams) -> LinkParams:
            return replace(link, mass=link.mass * factor, inertia=link.inertia * factor)

        return replace(
            self, shank=scale(self.shank), thigh=scale(self.thigh), body=scale(self.body)
        )


# (lower, upper) bounds of every numeric key: a value outside is refused with its range.
_LINK_RANGES = {'mass': (1e-3, 100.0), 'inertia': (1e-6, 10.0), 'a': (0.0, 2.0), 'b': (0.0, 2.0)}
_GROUND_RANGES = {'friction': (0.0, 5.0), 'stiffness': (1.0, 1e8), 'damping': (0.0, 1e6)}
_ACTUATOR_RANGES = {
    'G_er': (1.0, 1000.0),
    'G_je': (0.1, 100.0),
    'R_m': (1e-3, 100.0),
    'L_m': (1e-6, 1.0),
    'K_T': (1e-3, 10.0),
    'I_r': (1e-8, 1.0),
    'I_j': (1e-6, 10.0),
    'b_r': (0.0, 10.0),
    'b_e': (0.0, 100.0),
    'b_j': (0.0, 100.0),
    'K_e': (1.0, 1e7),
    'l_p': (0.0, 0.2),
    'r': (1e-3, 0.5),
    'encoder_counts': (1, 1 << 24),
    'supply_voltage': (1.0, 100.0),
    'max_voltage': (1.0, 100.0),
    'max_current': (0.1, 500.0),
    'max_deflection': (0.1, 3.1),
    'dry_friction': (0.0, 10.0),
}


def _number(where: str, key: str, value: Any, bounds: tuple[float, float]) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise DescriptionError(f'{where}.{key}: expected a number, got {value!r}') from None
    low, high = bounds
    if not low <= float(value) <= high:
        raise DescriptionError(
            f'{where}.{key} = {value} is out of range: allowed [{low:g}, {high:g}]'
        ) from None
    return float(value)


def _section(where: str, raw: Any, cls: type, ranges: dict[str, tuple[float, float]]) -> Any:
    if not isinstance(raw, dict):
        raise DescriptionError(f'{where}: expected a mapping, got {type(raw).__name__}') from None
    known = {f.name: f for f in fields(cls)}
    unknown = sorted(set(raw) - set(known))
    if unknown:
        raise DescriptionError(
            f'{where}: unknown key(s) {unknown}; allowed: {sorted(known)}'
        ) from None
    values: dict[str, Any] = {}
    for name, f in known.items():
        if name not in raw:
            if f.default is not MISSING or f.default_factory is not MISSING:
                continue  # the dataclass default applies
            raise DescriptionError(f'{where}: missing key {name!r}') from None
        if name in ranges:
            number = _number(where, name, raw[name], ranges[name])
            values[name] = int(number) if f.type in ('int', int) else number
        else:
            values[name] = raw[name]
    return cls(**values)


def robot_from_dict(raw: Any, source: str = '<dict>') -> RobotParams:
    """Build and validate a RobotParams from the parsed YAML mapping."""
    if not isinstance(raw, dict) or 'robot' not in raw:
        raise DescriptionError(f'{source}: expected a mapping with a top-level "robot" key')
    robot = raw['robot']
    if not isinstance(robot, dict):
        raise DescriptionError(f'{source}: "robot" must be a mapping')
    for key in ('name', 'gravity', 'links', 'ground'):
        if key not in robot:
            raise DescriptionError(f'{source}: robot: missing key {key!r}')
    links = robot['links']
    if not isinstance(links, dict):
        raise DescriptionError(f'{source}: robot.links must be a mapping')
    parsed_links = {}
    for name in ('shank', 'thigh', 'body'):
        if name not in links:
            raise DescriptionError(f'{source}: robot.links: missing link {name!r}')
        parsed_links[name] = _section(
            f'{source}: robot.links.{name}', links[name], LinkParams, _LINK_RANGES
        )
    actuators_raw = raw.get('actuators', {}) or {}
    if not isinstance(actuators_raw, dict):
        raise DescriptionError(f'{source}: actuators must be a mapping of name -> parameters')
    actuators = {}
    for name, section in actuators_raw.items():
        if name not in ACTUATOR_NAMES:
            raise DescriptionError(
                f'{source}: actuators: unknown actuator {name!r}; allowed: {list(ACTUATOR_NAMES)}'
            )
        act = _section(f'{source}: actuators.{name}', section, HypoSeaParams, _ACTUATOR_RANGES)
        if act.version not in ('v1', 'v2'):
            raise DescriptionError(
                f'{source}: actuators.{name}.version = {act.version!r}; allowed: v1, v2'
            )
        actuators[name] = act
    return RobotParams(
        name=str(robot['name']),
        gravity=_number(f'{source}: robot', 'gravity', robot['gravity'], (0.0, 30.0)),
        plane_tilt=_number(f'{source}: robot', 'plane_tilt', robot.get('plane_tilt', 0.0), TILT),
        ground=_section(f'{source}: robot.ground', robot['ground'], GroundParams, _GROUND_RANGES),
        actuators=actuators,
        **parsed_links,
    )


def config_path(name: str) -> Path:
    """Path of a shipped description by short name ('design', 'as_built') or a file path."""
    candidate = Path(name)
    if candidate.suffix in ('.yaml', '.yml') or candidate.exists():
        return candidate
    local = CONFIG_DIR / f'{name}.yaml'
    if local.exists():
        return local
    try:
        from ament_index_python.packages import get_package_share_directory

        shared = Path(get_package_share_directory('jimi_description')) / 'config' / f'{name}.yaml'
    except (ImportError, LookupError):
        shared = local
    if shared.exists():
        return shared
    shipped = sorted(p.stem for p in CONFIG_DIR.glob('*.yaml'))
    raise DescriptionError(f'unknown robot description {name!r}; shipped: {shipped}')


def load_robot(name_or_path: str | Path = 'design', params_file: str | Path = '') -> RobotParams:
    """Load and validate a robot description ('design', 'as_built' or a YAML path).

    params_file: a YAML whose `actuators:` section, and `links:` section if it has one (e.g.
    `jimi sysid`'s), are merged over the description's, key by key, before validation
    ('' = none).
    """
    path = config_path(str(name_or_path))
    if not path.exists():
        raise DescriptionError(f'robot description file not found: {path}')
    try:
        raw = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise DescriptionError(f'{path}: not valid YAML: {exc}') from None
    if params_file:
        raw = _with_actuators_of(raw, Path(params_file))
    return robot_from_dict(raw, f'{path} + {params_file}' if params_file else str(path))


def _merged(base: Any, section: dict[str, Any], kind: str, params_file: Path) -> dict[str, Any]:
    """`base`'s entries with `section`'s merged over them key by key; unknown names refused."""
    merged = dict(base or {})
    for name, values in section.items():
        if name not in merged:
            raise DescriptionError(
                f'params_file {params_file}: {kind} {name!r} is not in the description '
                f'(allowed {sorted(merged)})'
            )
        merged[name] = {**dict(merged[name] or {}), **dict(values or {})}
    return merged


def _with_actuators_of(raw: Any, params_file: Path) -> Any:
    """`raw` with the `actuators:` (and `links:`) entries of `params_file` merged over its own."""
    try:
        extra = yaml.safe_load(params_file.read_text()) or {}
    except OSError as exc:
        raise DescriptionError(f'params_file {params_file}: {exc.strerror}') from None
    except yaml.YAMLError as exc:
        raise DescriptionError(f'params_file {params_file}: not valid YAML: {exc}') from None
    section = extra.get('actuators') if isinstance(extra, dict) else None
    if not isinstance(section, dict) or not isinstance(raw, dict):
        raise DescriptionError(
            f'params_file {params_file}: no "actuators:" mapping (expected the YAML of '
            '`jimi sysid`: actuators: {hip: {K_e: ...}, ...})'
        )
    out = {**raw, 'actuators': _merged(raw.get('actuators'), section, 'actuator', params_file)}
    links = extra.get('links')
    if links is not None:
        if not isinstance(links, dict):
            raise DescriptionError(f'params_file {params_file}: "links:" is not a mapping')
        robot = dict(raw.get('robot') or {})
        out['robot'] = {**robot, 'links': _merged(robot.get('links'), links, 'link', params_file)}
    return out


IDENTIFIED = ('R_m', 'K_T', 'I_r', 'b_r', 'b_j', 'K_e', 'l_p')
"""The actuator values `jimi sysid` identifies that the nodes' diagnostics report."""


def link_summary(robot: RobotParams) -> str:
    """The link masses and inertias in use, for diagnostics ('body.mass=7.6 ...')."""
    return ' '.join(
        f'{name}.{key}={getattr(getattr(robot, name), key):.6g}'
        for name in ('body', 'thigh', 'shank')
        for key in ('mass', 'inertia')
    )


def actuator_summary(params: HypoSeaParams) -> str:
    """The identified values of one actuator in use, for diagnostics ('K_e=1234 ...')."""
    return ' '.join(f'{name}={getattr(params, name):.6g}' for name in IDENTIFIED)
