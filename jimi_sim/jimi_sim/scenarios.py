"""Closed-loop scenarios of the controller's acceptance list, runnable from the command line.

    python -m jimi_sim.scenarios list
    python -m jimi_sim.scenarios hop_in_place --robot design [--plant harness|jimi_sim]

Each scenario runs the controller against a plant in-process (no DDS) and prints its figures;
`--json` prints one JSON object. The plant is the rigid-contact harness (jimi_sim.harness) or
the simulator (jimi_sim.physics through jimi_sim.sim_plant), with ideal or HypoSEA actuators.
The HypoSEA plant simulates sliding (friction_slip): its foot slides where sticking would
leave the friction cone, and the figures count the slides and how far they went.
"""

from __future__ import annotations

import argparse
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field, replace
import json
import math
import sys
import time
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray
import pinocchio as pin

from jimi_common.contact import Contact
from jimi_control.controller import CentroidalController, ControlStatus, EstimatedState, Safety
from jimi_control.errors import PlantError
from jimi_control.gains import ControlGains, offline_gains
from jimi_control.phase import Phase
from jimi_description.params import RobotParams, load_robot
from jimi_sim.harness import HarnessConfig, HarnessSim
from jimi_sim.physics.slips import SlipEpisode

FloatArray = NDArray[np.float64]
CONTROL_DT = 1e-3  # [s], the node's 1 kHz


class Plant(Protocol):
    """What a scenario needs of a simulator."""

    @property
    def t(self) -> float:
        """Simulated time [s]."""
        ...

    def state(self) -> EstimatedState:
        """Current state (ground truth) with contact flag and GRF."""
        ...

    def apply(self, tau: FloatArray, duration: float) -> None:
        """Hold joint torques [hip, knee] [N m] for duration [s]."""
        ...

    def push(self, impulse_x: float) -> None:
        """Horizontal impulse [N s] on the torso."""
        ...

    def com(self) -> FloatArray:
        """CoM (x, z) [m]."""
        ...

    def cone_violations(self) -> int:
        """Contact forces / impulses outside the friction cone so far."""
        ...

    def slips(self) -> list[SlipEpisode] | None:
        """The foot's slides so far; None where the plant does not simulate sliding."""
        ...


class HarnessPlant:
    """jimi_sim.harness.HarnessSim as a Plant."""

    def __init__(self, robot: RobotParams, step_x: float = math.inf, step_height: float = 0.0):
        """Rigid ground, optional terrain step; starts 5 cm above the ground."""
        self.sim = HarnessSim(robot, HarnessConfig(step_x=step_x, step_height=step_height))
        self.sim.reset_drop(0.05, hip=0.45, knee=-0.9)

    @property
    def t(self) -> float:
        """Simulated time [s]."""
        return self.sim.t

    def state(self) -> EstimatedState:
        """Ground truth."""
        s = self.sim
        return EstimatedState(
            stamp=s.t,
            q=s.q.copy(),
            v=s.v.copy(),
            contact=Contact.STANCE if s.in_contact else Contact.FLIGHT,
            grf=s.grf,
        )

    def apply(self, tau: FloatArray, duration: float) -> None:
        """Advance."""
        self.sim.step(tau, duration)

    def push(self, impulse_x: float) -> None:
        """Torso impulse."""
        self.sim.push(impulse_x)

    def com(self) -> FloatArray:
        """CoM."""
        c = pin.centerOfMass(self.sim.model, self.sim.data, self.sim.q)
        return np.array([c[0], c[2]])

    def cone_violations(self) -> int:
        """Count."""
        return self.sim.cone_violations

    def slips(self) -> list[SlipEpisode] | None:
        """The harness pins the foot: it reports cone violations but does not slide."""
        return None


@dataclass
class Hop:
    """One completed hop (lift-off to the next lift-off)."""

    liftoff_time: float  # [s]
    apex_height: float  # CoM rise above lift-off [m]
    speed: float  # mean CoM x speed over the hop [m/s]


@dataclass
class RunResult:
    """What a closed-loop run produced."""

    duration: float  # simulated [s]
    hops: list[Hop] = field(default_factory=list)
    fallen: bool = False
    reason: str = ''
    cone_violations: int = 0  # whole run
    cone_violations_steady: int = 0  # after the 10th hop (steady hopping)
    slips: list[SlipEpisode] | None = None  # whole run; None: the plant does not slide
    steady_from: float = math.inf  # sim time of the 10th hop's lift-off [s]
    qp_failures: int = 0
    wall_time: float = 0.0
    final_x: float = 0.0
    samples_x: list[tuple[float, float]] = field(default_factory=list)  # (t, com x)

    def mean_speed(self, t0: float, t1: float) -> float:
        """Mean CoM x speed between t0 and t1 [m/s] from the recorded CoM."""
        pts = [(t, x) for t, x in self.samples_x if t0 <= t <= t1]
        if len(pts) < 2:
            return float('nan')
        return (pts[-1][1] - pts[0][1]) / (pts[-1][0] - pts[0][0])


def run(
    plant: Plant,
    controller: CentroidalController,
    duration: float,
    events: Callable[[float, Plant, CentroidalController], None] | None = None,
    delay_steps: int = 0,
    control_every: int = 1,
) -> RunResult:
    """Run the loop at 1 kHz for `duration` [s]; `events(t, plant, ctrl)` runs every step.

    delay_steps: transport delay of the torques in control periods (state -> torque -> plant).
    control_every: the controller steps every that many periods and its torques are held in
    between (a controller slower than the 1 kHz plant and torque loops).
    """
    controller.arm(True)
    result = RunResult(duration=duration)
    start = time.perf_counter()
    prev_phase = -1
    violations_at_settle: int | None = None
    prev_td: tuple[float, float] | None = None  # (t, com x) at the previous touch-down
    status: ControlStatus | None = None
    steps = round(duration / CONTROL_DT)
    pipeline: deque[FloatArray] = deque([np.zeros(2)] * delay_steps)
    held: FloatArray = np.zeros(2)  # the controller's latest torques [N m]
    for k in range(steps):
        t = plant.t
        if events is not None:
            events(t, plant, controller)
        if k % control_every == 0 or status is None:
            held, status = controller.step(t, plant.state())
        assert status is not None
        tau = held
        if delay_steps > 0:
            pipeline.append(tau)
            tau = pipeline.popleft()
        if status.safety_state != Safety.ARMED:
            result.fallen = True
            result.reason = status.safety_reason
            break
        try:
            plant.apply(tau, CONTROL_DT)
        except PlantError as exc:
            result.fallen = True
            result.reason = str(exc)
            break
        if k % 10 == 0:
            result.samples_x.append((plant.t, float(plant.com()[0])))
        if (
            status.phase == Phase.STANCE and prev_phase == Phase.FLIGHT
        ):  # touch-down: the hop before it is complete
            x = float(plant.com()[0])
            if prev_td is not None and status.hop_count > 0:
                speed = (x - prev_td[1]) / (t - prev_td[0])
                result.hops.append(Hop(status.last_liftoff, status.apex_height, speed))
            prev_td = (t, x)
        prev_phase = status.phase
        if violations_at_settle is None and status.hop_count >= 10:
            violations_at_settle = plant.cone_violations()
            result.steady_from = t
    result.wall_time = time.perf_counter() - start
    result.cone_violations = plant.cone_violations()
    result.slips = plant.slips()
    if violations_at_settle is not None:
        result.cone_violations_steady = result.cone_violations - violations_at_settle
    result.qp_failures = status.qp_failures if status is not None else 0
    result.final_x = float(plant.com()[0])
    return result


PLANTS = ('harness', 'jimi_sim', 'jimi_sim_hyposea')


def make_plant(
    kind: str,
    robot: RobotParams,
    step_x: float = math.inf,
    step_height: float = 0.0,
    friction_slip: bool | None = None,
) -> Plant:
    """'harness' (own rigid-contact sim), 'jimi_sim' (ideal torques) or 'jimi_sim_hyposea'.

    friction_slip (jimi_sim plants): the foot slides where sticking would leave the cone;
    None = the plant's default, on for jimi_sim_hyposea, off for jimi_sim.
    """
    if kind == 'harness':
        return HarnessPlant(robot, step_x=step_x, step_height=step_height)
    if kind in ('jimi_sim', 'jimi_sim_hyposea'):
        from jimi_sim.sim_plant import JimiSimPlant

        hyposea = kind == 'jimi_sim_hyposea'
        return JimiSimPlant(
            robot,
            step_x=step_x,
            step_height=step_height,
            actuators='hyposea' if hyposea else 'ideal',
            initial='standing' if hyposea else 'drop',
            substeps=2 if hyposea else 1,
            friction_slip=hyposea if friction_slip is None else friction_slip,
        )
    raise ValueError(f'plant = {kind!r}; allowed: {list(PLANTS)}')


# ------------------------------------------------------------------ scenarios


def plant_gains(plant: str) -> ControlGains:
    """The controller's offline gains for a plant: HypoSEA overrides on jimi_sim_hyposea."""
    return offline_gains(hyposea=plant == 'jimi_sim_hyposea')


def _slip_summary(res: RunResult) -> dict[str, Any]:
    """The foot's slides, if the plant simulates them: counts, distances [mm].

    Count and largest distance for the whole run and after hop 10, median distance.
    """
    if res.slips is None:
        return {}
    distances = [1e3 * s.distance for s in res.slips]
    steady = [1e3 * s.distance for s in res.slips if s.start >= res.steady_from]
    return {
        'slips': len(res.slips),
        'slips_after_hop_10': len(steady),
        'slip_max_mm': max(distances, default=0.0),
        'slip_max_mm_after_hop_10': max(steady, default=0.0),
        'slip_median_mm': float(np.median(distances)) if distances else 0.0,
    }


def _summary(res: RunResult, skip: int = 5) -> dict[str, Any]:
    steady = res.hops[skip:]
    apex = [h.apex_height for h in steady if math.isfinite(h.apex_height)]
    return {
        'hops': len(res.hops),
        'fallen': res.fallen,
        'reason': res.reason,
        'cone_violations': res.cone_violations,
        'cone_violations_after_hop_10': res.cone_violations_steady,
        **_slip_summary(res),
        'qp_failures': res.qp_failures,
        'apex_mean': float(np.mean(apex)) if apex else float('nan'),
        'apex_std': float(np.std(apex)) if apex else float('nan'),
        'sim_time': res.duration,
        'wall_time': res.wall_time,
    }


def hop_in_place(
    plant: str,
    robot_name: str,
    hops: int = 100,
    model_scale: float = 1.0,
    delay: int = 0,
    control_every: int = 1,
):
    """>= `hops` hops in place, with model error, torque delay or a slower controller.

    model_scale scales the controller's inertias; `delay` delays the torques by that many
    periods; the controller steps every `control_every` periods (torques held between).
    """
    robot = load_robot(robot_name)
    model = robot.with_scaled_inertia(model_scale) if model_scale != 1.0 else None
    ctrl = CentroidalController(robot, plant_gains(plant), model=model)
    res = run(
        make_plant(plant, robot),
        ctrl,
        duration=0.55 * (hops + 3),
        delay_steps=delay,
        control_every=control_every,
    )
    out = _summary(res)
    out['drift_x'] = res.final_x
    out['model_scale'] = model_scale
    out['delay_ms'] = delay * CONTROL_DT * 1e3
    out['control_rate_hz'] = 1.0 / (control_every * CONTROL_DT)
    return out


LINK_ERROR = 0.10  # [-] each leg link's mass and inertia, the torso's inertia, at most off by
TORSO_MASS_ERROR = 0.15  # [-] the torso's mass
TORSO_COM_ERROR = 0.03  # [m] the torso's CoM along its axis


def robot_off_by(
    robot: RobotParams,
    mass: dict[str, float],
    inertia: dict[str, float],
    com_shift: float,
) -> RobotParams:
    """`robot` with its links' masses and inertias off by relative errors, its torso CoM moved.

    mass, inertia: per link name, the relative error [-] (a link not named: 0); com_shift:
    the torso's CoM along its axis [m] (+: away from the hip), its joints where they were.
    """
    links = {
        name: replace(
            getattr(robot, name),
            mass=getattr(robot, name).mass * (1.0 + mass.get(name, 0.0)),
            inertia=getattr(robot, name).inertia * (1.0 + inertia.get(name, 0.0)),
        )
        for name in ('body', 'thigh', 'shank')
    }
    body = links['body']
    links['body'] = replace(body, a=body.a + com_shift, b=body.b - com_shift)
    return replace(robot, **links)


def robot_off_its_model(robot: RobotParams, rng: np.random.Generator) -> RobotParams:
    """`robot` with its links drawn off it: uniform within the *_ERROR bounds above.

    The lab moves the battery and the laptop in the torso (thesis 8.2), and identified links
    come with errors: the plant is this robot, the controller keeps the description's.
    """

    def off(bound: float) -> float:
        return float(rng.uniform(-bound, bound))

    mass, inertia = {}, {}
    for name in ('thigh', 'shank'):
        mass[name], inertia[name] = off(LINK_ERROR), off(LINK_ERROR)
    com_shift = off(TORSO_COM_ERROR)
    mass['body'], inertia['body'] = off(TORSO_MASS_ERROR), off(LINK_ERROR)
    return robot_off_by(robot, mass, inertia, com_shift)


def model_error(
    plant: str, robot_name: str, seed: int = 0, hops: int = 50, friction_slip: bool | None = None
):
    """>= `hops` hops in place on a robot drawn off the controller's model (seed: the draw).

    friction_slip: as in make_plant (None: the plant's default).
    """
    model = load_robot(robot_name)
    truth = robot_off_its_model(model, np.random.default_rng(seed))
    ctrl = CentroidalController(model, plant_gains(plant))
    terrain = make_plant(plant, truth, friction_slip=friction_slip)
    res = run(terrain, ctrl, duration=0.55 * (hops + 3))
    out = _summary(res)
    out.update(
        seed=seed,
        drift_x=res.final_x,
        body_mass_off=truth.body.mass / model.body.mass - 1.0,
        body_com_shift=truth.body.a - model.body.a,
        hopped=len(res.hops) >= hops and not res.fallen,
    )
    return out


def apex(plant: str, robot_name: str, target: float):
    """Apex command `target` [m]: mean of 20 hops after 10 settling hops."""
    robot = load_robot(robot_name)
    ctrl = CentroidalController(robot, plant_gains(plant))
    ctrl.set_apex_target(target)
    res = run(make_plant(plant, robot), ctrl, duration=0.62 * 32)
    out = _summary(res, skip=10)
    apexes = [h.apex_height for h in res.hops[10:30]]
    out['target'] = target
    out['apex_mean'] = float(np.mean(apexes)) if apexes else float('nan')
    out['within_10pct'] = bool(apexes) and abs(out['apex_mean'] - target) <= 0.1 * target
    return out


def speed(plant: str, robot_name: str, target: float):
    """Forward speed `target` [m/s], ramped over 1.5-6.5 s: mean CoM speed over 8-18 s."""
    robot = load_robot(robot_name)
    ctrl = CentroidalController(robot, plant_gains(plant))

    def events(t: float, _plant: Plant, c: CentroidalController) -> None:
        c.set_speed_target(target * min(max(t - 1.5, 0.0) / 5.0, 1.0))

    res = run(make_plant(plant, robot), ctrl, duration=18.0, events=events)
    out = _summary(res)
    out['target'] = target
    out['mean_speed'] = res.mean_speed(8.0, 18.0)
    out['within_0.1'] = (not res.fallen) and abs(out['mean_speed'] - target) <= 0.1
    return out


def push(plant: str, robot_name: str, impulse: float = 5.0):
    """A horizontal impulse [N s] on the torso mid-stance; hops until the hop speed recovers."""
    robot = load_robot(robot_name)
    ctrl = CentroidalController(robot, plant_gains(plant))
    state = {'done': False, 'hop': 0}

    def events(t: float, p: Plant, c: CentroidalController) -> None:
        st = c.status
        if (
            not state['done']
            and st.hop_count >= 10
            and st.phase == Phase.STANCE
            and st.sigma >= 0.5
        ):
            p.push(impulse)
            state['done'] = True
            state['hop'] = st.hop_count

    res = run(make_plant(plant, robot), ctrl, duration=12.0, events=events)
    out = _summary(res)
    after = [h.speed for h in res.hops[state['hop'] - 1 :]]  # the pushed hop first
    # Recovered at hop k: that hop and the 4 after it all within 0.1 m/s of standing still.
    recovered = next(
        (k for k in range(len(after) - 4) if all(abs(s) < 0.1 for s in after[k : k + 5])), None
    )
    out['impulse'] = impulse
    out['hop_speeds_after_push'] = [round(s, 3) for s in after[:10]]
    out['hops_to_recover'] = recovered
    out['recovered_within_5'] = recovered is not None and recovered <= 5 and not res.fallen
    return out


# (apex [m], speed [m/s], duration [s]) of the step scenario per plant: on the HypoSEAs the
# gait's 6 cm apex does not clear a 10 cm step up (the foot catches its edge); 8 cm does
STEP_GAIT = {'jimi_sim_hyposea': (0.08, 0.3, 30.0)}
STEP_GAIT_DEFAULT = (0.15, 0.5, 12.0)


def step_up(plant: str, robot_name: str, height: float = 0.10, friction_slip: bool | None = None):
    """Hop forward onto a `height` [m] step at x = 1 m (negative: a step down).

    friction_slip: as in make_plant (None: the plant's default).
    """
    robot = load_robot(robot_name)
    apex_m, speed_ms, duration = STEP_GAIT.get(plant, STEP_GAIT_DEFAULT)
    ctrl = CentroidalController(robot, plant_gains(plant))
    ctrl.set_apex_target(apex_m)

    def events(t: float, _plant: Plant, c: CentroidalController) -> None:
        c.set_speed_target(speed_ms * min(max(t - 1.5, 0.0) / 3.0, 1.0))

    terrain = make_plant(plant, robot, 1.0, height, friction_slip)
    res = run(terrain, ctrl, duration, events)
    out = _summary(res)
    out.update(height=height, apex_command=apex_m, speed_command=speed_ms)
    out['final_x'] = res.final_x
    out['crossed_step'] = res.final_x > 1.3 and not res.fallen
    return out


COMMAND_STEPS = (
    (0.0, 0.06, 0.0),
    (6.0, 0.08, 0.0),
    (12.0, 0.04, 0.0),
    (18.0, 0.06, 0.3),
    (24.0, 0.06, 0.0),
    (30.0, 0.08, 0.2),
    (36.0, 0.05, 0.45),
    (42.0, 0.06, 0.0),
)
"""(time [s], apex [m], speed [m/s]) commands stepped while hopping: across the HypoSEA
envelope (jimi_sim.envelope) and back."""
STEP_SETTLE_APEX = 0.15  # a hop is settled within this share of the apex command [-]
STEP_SETTLE_SPEED = 0.1  # ... and this of the speed command [m/s]


def settled_after(hops: list[Hop], apex: float, speed: float) -> int | None:
    """Hops before three in a row are within the settling band of (apex, speed); None: never."""
    for k in range(len(hops) - 2):
        if all(
            abs(h.apex_height - apex) <= STEP_SETTLE_APEX * apex
            and abs(h.speed - speed) <= STEP_SETTLE_SPEED
            for h in hops[k : k + 3]
        ):
            return k
    return None


def command_steps(plant: str, robot_name: str):
    """Apex and speed commands stepped (COMMAND_STEPS) while hopping: hops to settle each."""
    robot = load_robot(robot_name)
    ctrl = CentroidalController(robot, plant_gains(plant))

    def events(t: float, _plant: Plant, c: CentroidalController) -> None:
        for t0, apex_cmd, speed_cmd in reversed(COMMAND_STEPS):
            if t >= t0:
                c.set_apex_target(apex_cmd)
                c.set_speed_target(speed_cmd)
                break

    end = COMMAND_STEPS[-1][0] + 6.0
    res = run(make_plant(plant, robot), ctrl, end, events=events)
    out = _summary(res)
    steps = []
    bounds = [s[0] for s in COMMAND_STEPS[1:]] + [end]
    for (t0, apex_cmd, speed_cmd), t1 in zip(COMMAND_STEPS, bounds, strict=True):
        hops = [h for h in res.hops if t0 <= h.liftoff_time < t1]
        steps.append(
            {
                'at_s': t0,
                'apex_m': apex_cmd,
                'speed_m_s': speed_cmd,
                'hops': len(hops),
                'settled_after_hops': settled_after(hops, apex_cmd, speed_cmd),
                'last_apex_m': round(hops[-1].apex_height, 4) if hops else math.nan,
                'last_speed_m_s': round(hops[-1].speed, 3) if hops else math.nan,
            }
        )
    out['steps'] = steps
    return out


SCENARIOS: dict[str, Callable[..., dict[str, Any]]] = {
    'hop_in_place': hop_in_place,
    'apex': apex,
    'speed': speed,
    'push': push,
    'step_up': step_up,
    'model_error': model_error,
    'command_steps': command_steps,
}


def main(argv: list[str] | None = None) -> int:
    """Command line entry point."""
    fmt = argparse.RawTextHelpFormatter
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=fmt)
    ap.add_argument('scenario', choices=[*SCENARIOS, 'list'])
    ap.add_argument('--robot', default='design')
    ap.add_argument('--plant', default='harness', choices=PLANTS)
    ap.add_argument('--target', type=float, default=None, help='apex [m] / speed [m/s]')
    ap.add_argument('--hops', type=int, default=100)
    ap.add_argument('--model-scale', type=float, default=1.0)
    ap.add_argument('--impulse', type=float, default=5.0)
    ap.add_argument('--seed', type=int, default=0, help='model_error: the draw')
    ap.add_argument('--height', type=float, default=0.10, help='step_up: [m], < 0 a step down')
    ap.add_argument('--delay', type=int, default=0, help='torque delay [control periods]')
    ap.add_argument(
        '--friction-slip',
        choices=('on', 'off'),
        default=None,
        help="step_up, model_error: the foot slides outside the cone (default: the plant's, "
        'on for HypoSEAs)',
    )
    ap.add_argument(
        '--control-every', type=int, default=1, help='controller step every N periods [-]'
    )
    ap.add_argument('--json', action='store_true')
    args = ap.parse_args(argv)
    if args.scenario == 'list':
        for name, fn in SCENARIOS.items():
            print(f'{name:14s} {(fn.__doc__ or "").strip()}')
        return 0
    fn = SCENARIOS[args.scenario]
    if args.scenario == 'hop_in_place':
        if args.control_every < 1:
            ap.error(f'--control-every {args.control_every}: allowed 1 or more')
        out = fn(
            args.plant, args.robot, args.hops, args.model_scale, args.delay, args.control_every
        )
    elif args.scenario in ('apex', 'speed'):
        default = 0.10 if args.scenario == 'apex' else 0.5
        out = fn(args.plant, args.robot, args.target if args.target is not None else default)
    elif args.scenario == 'push':
        out = fn(args.plant, args.robot, args.impulse)
    elif args.scenario == 'step_up':
        slip = None if args.friction_slip is None else args.friction_slip == 'on'
        out = fn(args.plant, args.robot, args.height, slip)
    elif args.scenario == 'model_error':
        slip = None if args.friction_slip is None else args.friction_slip == 'on'
        out = fn(args.plant, args.robot, args.seed, args.hops, slip)
    else:
        out = fn(args.plant, args.robot)
    out = {'scenario': args.scenario, 'robot': args.robot, 'plant': args.plant, **out}
    if args.json:
        print(json.dumps(out))
    else:
        for k, v in out.items():
            print(f'{k:24s} {v}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
