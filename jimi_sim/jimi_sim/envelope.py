"""The hopping envelope on the HypoSEAs: a systematic search on the simulator, and what binds.

    python -m jimi_sim.envelope [--robot as_built] [--apex 0.04 0.06 ...] [--speed 0 0.2 ...]
        [--duration 10] [--json FILE] [--figure FILE]

For every commanded (apex height, forward speed) of a grid, the centroidal controller (HypoSEA
gains) hops the simulated robot (jimi_sim: HypoSEAs with their winding, rotor, gears and
spring, the torque loops at every simulator step, rigid ground) for `duration` seconds, the
speed ramped in over the first 2 s. After the settling hops it records what the hops achieved
(mean apex, mean CoM speed) and how close each actuator came to each of its limits (the 99th
percentile of its samples over the steady hops: a clamp touched once does not bind):

- spring torque: |tau_ee| against SPRING_TORQUE_RATING (the HypoSEA-v2 design rating);
- spring deflection: |theta_e| against the actuator's max_deflection;
- motor speed: the back-EMF K_T |thetadot_r| against the bus voltage (the joint itself can
  move faster: the spring lets it);
- voltage: |v_a| against the bus voltage;
- current: |i_m| against max_current.

A point hops when it makes its hops without a fall; the envelope is the achieved (speed,
apex) of the points that hop. At each point the limit used most is named: where the points
that fail use a limit to 95 % or more, that limit binds (the robot's edge); where they fail
with every limit below it, the controller gives up first (the controller's edge). It is a
search with the controller, not a trajectory optimization: the region is what this controller
reaches, and the utilizations tell whether a physical limit stops it.
"""

from __future__ import annotations

import argparse
from dataclasses import asdict, dataclass, field
import json
import math
from pathlib import Path
import sys

import numpy as np

from jimi_control.controller import CentroidalController
from jimi_description.params import ACTUATOR_NAMES, RobotParams, load_robot
from jimi_sim.scenarios import CONTROL_DT, Plant, make_plant, plant_gains, run

SPRING_TORQUE_RATING = 70.0  # [N m] HypoSEA-v2 design output torque (tested to ~65)
LIMITS = ('spring torque', 'deflection', 'motor speed', 'voltage', 'current')
BINDING = 0.95  # utilization from which a limit counts as reached
UTILIZATION_PERCENTILE = 99.0  # of the steady hops' samples [%]
SETTLE_HOPS = 5
FALL_MARGIN = 0.5  # [s] before a fall left out of the utilizations
RAMP = 2.0  # [s] speed ramp


@dataclass
class EnvelopePoint:
    """One commanded point and what the robot did there."""

    apex_target: float  # [m]
    speed_target: float  # [m/s]
    hops: int = 0
    fallen: bool = False
    reason: str = ''
    apex: float = math.nan  # mean achieved apex over the steady hops [m]
    speed: float = math.nan  # mean achieved CoM speed over the steady hops [m/s]
    cone_violations: int = 0
    # per limit: the largest utilization over both joints [-], and which joint
    utilization: dict[str, float] = field(default_factory=dict)
    joint: dict[str, str] = field(default_factory=dict)

    @property
    def hopped(self) -> bool:
        """Made more than the settling hops without a fall."""
        return not self.fallen and self.hops > SETTLE_HOPS + 3

    @property
    def binding(self) -> str:
        """'<joint> <limit>' used most, or 'controller' when nothing reached BINDING."""
        name = max(self.utilization, key=lambda k: self.utilization[k])
        if self.utilization[name] >= BINDING:
            return f'{self.joint[name]} {name}'
        return 'controller'


def evaluate(
    robot: RobotParams, apex: float, speed: float, duration: float = 10.0
) -> EnvelopePoint:
    """Hop at one commanded (apex [m], speed [m/s]) and measure (module docstring)."""
    point = EnvelopePoint(apex, speed)
    ctrl = CentroidalController(robot, plant_gains('jimi_sim_hyposea'))
    ctrl.set_apex_target(apex)
    stamps: list[float] = []
    samples: dict[tuple[str, str], list[float]] = {
        (k, n): [] for k in LIMITS for n in ACTUATOR_NAMES
    }

    def events(t: float, plant: Plant, c: CentroidalController) -> None:
        c.set_speed_target(speed * min(t / RAMP, 1.0))
        if c.status.hop_count < SETTLE_HOPS:
            return
        sim = plant.sim  # type: ignore[attr-defined]
        for name in ACTUATOR_NAMES:
            a, p = sim.actuator_truth(name), robot.actuators[name]
            use = {
                'spring torque': abs(a.spring_torque) / SPRING_TORQUE_RATING,
                'deflection': abs(a.spring_deflection) / p.max_deflection,
                'motor speed': p.K_T * abs(a.rotor_velocity) / a.bus_voltage,
                'voltage': abs(a.applied_voltage) / a.bus_voltage,
                'current': abs(a.motor_current) / p.max_current,
            }
            for key, value in use.items():
                samples[(key, name)].append(value)
        stamps.append(t)

    result = run(make_plant('jimi_sim_hyposea', robot), ctrl, duration, events=events)
    steady = result.hops[SETTLE_HOPS:]
    point.hops = len(result.hops)
    point.fallen, point.reason = result.fallen, result.reason
    point.cone_violations = result.cone_violations
    apexes = [h.apex_height for h in steady if math.isfinite(h.apex_height)]
    speeds = [h.speed for h in steady if math.isfinite(h.speed)]
    point.apex = float(np.mean(apexes)) if apexes else math.nan
    point.speed = float(np.mean(speeds)) if speeds else math.nan
    # a fall's last half second (the joints flailing) says nothing about the limits
    keep = len(stamps)
    if result.fallen and stamps:
        keep = int(np.searchsorted(stamps, stamps[-1] - FALL_MARGIN))
    peaks: dict[str, float] = {}
    joint: dict[str, str] = {}
    for key in LIMITS:  # a high percentile: one sample at a clamp is not a binding limit
        for name in ACTUATOR_NAMES:
            values = samples[(key, name)][:keep]
            use = float(np.percentile(values, UTILIZATION_PERCENTILE)) if values else 0.0
            if use >= peaks.get(key, -1.0):
                peaks[key], joint[key] = use, name
    point.utilization = {k: round(v, 3) for k, v in peaks.items()}
    point.joint = joint
    return point


def search(
    robot: RobotParams, apexes: list[float], speeds: list[float], duration: float
) -> list[EnvelopePoint]:
    """Every grid point, printed as it finishes."""
    out = []
    for apex in apexes:
        for speed in speeds:
            p = evaluate(robot, apex, speed, duration)
            mark = 'hops' if p.hopped else f'fails ({p.reason or "too few hops"})'
            print(
                f'apex {apex:.3f} m, speed {speed:.2f} m/s: {mark}; achieved apex '
                f'{p.apex:.3f} m, speed {p.speed:.2f} m/s; most used: {p.binding} '
                f'({max(p.utilization.values()):.2f})',
                file=sys.stderr,
            )
            out.append(p)
    return out


def draw(points: list[EnvelopePoint], path: Path) -> None:
    """The envelope: achieved (speed, apex) of the points that hop, the limits at the edge."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 5.5))
    ok = [p for p in points if p.hopped]
    bad = [p for p in points if not p.hopped]
    labels = sorted({p.binding for p in points})
    colors = {name: plt.cm.tab10(k % 10) for k, name in enumerate(labels)}
    for name in labels:
        sel = [p for p in ok if p.binding == name]
        if sel:
            ax.scatter([p.speed for p in sel], [p.apex for p in sel], color=colors[name],
                       marker='o', label=f'hops, most used: {name}')  # fmt: skip
        sel = [p for p in bad if p.binding == name]
        if sel:
            ax.scatter([p.speed_target for p in sel], [p.apex_target for p in sel],
                       color=colors[name], marker='x', s=60,
                       label=f'fails (at its command), most used: {name}')  # fmt: skip
    for p in ok:
        ax.annotate('', (p.speed, p.apex), (p.speed_target, p.apex_target),
                    arrowprops={'arrowstyle': '-', 'color': '0.8', 'lw': 0.6})  # fmt: skip
    ax.set_xlabel('forward speed [m/s] (achieved; x: commanded)')
    ax.set_ylabel('apex height [m] (achieved; x: commanded)')
    ax.set_title('Hopping envelope on the HypoSEAs (jimi_sim, centroidal controller)')
    ax.legend(fontsize=7, loc='best')
    ax.grid(alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    """CLI (module docstring)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--robot', default='as_built')
    parser.add_argument('--apex', type=float, nargs='+', default=[0.04, 0.06, 0.08, 0.10, 0.12])
    parser.add_argument('--speed', type=float, nargs='+', default=[0.0, 0.2, 0.4, 0.6, 0.8])
    parser.add_argument('--duration', type=float, default=10.0, help='per point [s]')
    parser.add_argument('--json', default=None, help='write the points as JSON')
    parser.add_argument('--figure', default=None, help='write the envelope figure (PNG)')
    args = parser.parse_args(argv)
    if args.duration < 20 * CONTROL_DT * 100:
        parser.error(f'--duration {args.duration} s: needs at least 2 s')
    robot = load_robot(args.robot)
    points = search(robot, args.apex, args.speed, args.duration)
    if args.json:
        rows = [asdict(p) | {'hopped': p.hopped, 'binding': p.binding} for p in points]
        Path(args.json).write_text(json.dumps(rows, indent=1))
    if args.figure:
        draw(points, Path(args.figure))
    hopped = [p for p in points if p.hopped]
    if hopped:
        top = max(hopped, key=lambda p: p.apex)
        fast = max(hopped, key=lambda p: p.speed)
        print(
            f'highest apex {top.apex:.3f} m (commanded {top.apex_target} m, speed '
            f'{top.speed:.2f} m/s); fastest {fast.speed:.2f} m/s (apex {fast.apex:.3f} m)'
        )
    return 0


if __name__ == '__main__':
    sys.exit(main())
