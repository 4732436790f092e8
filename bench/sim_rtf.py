"""Simulator speed: headless real-time factor of the full JIMI model, beside MuJoCo.

    python bench/sim_rtf.py [--seconds 3] [--repeats 3] [--json]

Cases (all dt = 1 ms, sensors off, passive: zero motor duty / torque):
1. full: rigid contact, two HypoSEA-v2 (RL motor, rotor, spring 4.4), drop onto the ground and
   stand (stance = the KKT solve of 3.34 every RK4 stage; touch-down root finding + 3.43),
   with the default compiled derivative (numba) and, as `_pinocchio`, with the Pinocchio one;
2. ideal: the same with ideal torque actuators (no electromechanics);
3. flight: HypoSEA model in free flight (ABA only, no contact);
4. mujoco: MuJoCo (PyPI `mujoco`) stepping the same planar model (MJCF built here from the
   same RobotParams: slide x, slide z, hinge pitch, hip, knee, point-like foot sphere, joint
   damping b_j; RK4 at 1 ms; soft contact, ideal torque motors), same drop;
5. node_runner_*: what the `simulator` node steps (jimi_sim.runner.SimRunner: boards, physics,
   sensors on, standing, no DDS), compiled and Pinocchio derivative.
Reported: real-time factor RTF = simulated s / wall s (median of the repeats), the RTF implied
by the median step time (dt / p50: what one uncontended core gives, robust to other load),
per-step time median / p99 [us], and the ratios full / mujoco and compiled / pinocchio. The
cases run interleaved (each once per repeat), so machine load falls on all of them alike. The
thesis' own simulator managed "several hundred dynamics timesteps per second" (3.5) at
dt = 2 ms: an RTF of ~0.5-1.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
import os
import statistics
import sys
import time

import numpy as np

from jimi_description.model import thesis_to_model
from jimi_description.params import RobotParams, load_robot
from jimi_sim.physics import SimConfig, SimState, Simulator

sys.path.insert(0, os.path.dirname(__file__))
from common import emit, machine, summarize

DT = 1e-3
FOOT_RADIUS = 0.005  # [m] MuJoCo foot sphere (our foot is a point)


def _time_steps(step: Callable[[], object], n: int) -> tuple[float, list[float]]:
    """Call step() n times: (total wall time [s], each call's time [s])."""
    times = []
    clock = time.perf_counter
    start = clock()
    for _ in range(n):
        t0 = clock()
        step()
        times.append(clock() - t0)
    return clock() - start, times


def _run_ours(config: SimConfig, initial: str | SimState, seconds: float) -> tuple[float, list]:
    sim = Simulator(load_robot('design'), config)
    u = {'hip': 0.0, 'knee': 0.0}
    sim.reset(initial)
    sim.step(u)  # warm-up: the first compiled call loads numba's cache (or compiles)
    sim.reset(initial)
    wall, times = _time_steps(lambda: sim.step(u), round(seconds / DT))
    return sim.t / wall, times


def _run_runner(dynamics: str, seconds: float) -> tuple[float, list]:
    """What the `simulator` node steps: boards + physics + sensors (SimRunner), no DDS."""
    from jimi_sim.runner import SimRunner

    runner = SimRunner(
        load_robot('design'), SimConfig(actuators='hyposea', dynamics=dynamics), 'standing'
    )
    runner.step()  # warm-up (numba cache)
    n = round(seconds / DT)
    wall, times = _time_steps(runner.step, n)
    return n * DT / wall, times


def mjcf(robot: RobotParams) -> str:
    """MJCF of planar JIMI from the same description (model coordinates of jimi_description)."""
    s, t, b = robot.shank, robot.thigh, robot.body
    bj = robot.actuators['hip'].b_j if robot.actuators else 0.0

    def inertial(link, z):
        i = link.inertia
        return f'<inertial pos="0 0 {z}" mass="{link.mass}" diaginertia="{i} {i} {i}"/>'

    return f"""
<mujoco model="jimi_planar">
  <compiler inertiafromgeom="false" angle="radian"/>
  <option timestep="{DT}" integrator="RK4" gravity="0 0 {-robot.plane_gravity}"/>
  <worldbody>
    <geom name="floor" type="plane" size="20 20 0.1" friction="{robot.ground.friction} 0 0"/>
    <body name="body">
      <joint name="x" type="slide" axis="1 0 0"/>
      <joint name="z" type="slide" axis="0 0 1"/>
      <joint name="pitch" type="hinge" axis="0 -1 0"/>
      {inertial(b, b.a)}
      <body name="thigh">
        <joint name="hip" type="hinge" axis="0 -1 0" damping="{bj}"/>
        {inertial(t, -t.b)}
        <body name="shank" pos="0 0 {-t.length}">
          <joint name="knee" type="hinge" axis="0 -1 0" damping="{bj}"/>
          {inertial(s, -s.b)}
          <geom name="foot" type="sphere" size="{FOOT_RADIUS}" pos="0 0 {-s.length}"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor joint="hip"/>
    <motor joint="knee"/>
  </actuator>
</mujoco>
"""


def _run_mujoco(robot: RobotParams, seconds: float) -> tuple[float, list]:
    import mujoco

    model = mujoco.MjModel.from_xml_string(mjcf(robot))
    data = mujoco.MjData(model)
    q = thesis_to_model(0.3, -0.3, -0.12, 0.0, 0.2 + FOOT_RADIUS, robot)  # the 'drop' state
    data.qpos[:] = q
    data.ctrl[:] = 0.0
    wall, times = _time_steps(lambda: mujoco.mj_step(model, data), round(seconds / DT))
    return data.time / wall, times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--seconds', type=float, default=3.0, help='simulated s per repeat')
    parser.add_argument('--repeats', type=int, default=3)
    parser.add_argument('--json', action='store_true')
    args = parser.parse_args()
    robot = load_robot('design')
    flight = SimState(q=tuple(thesis_to_model(0.3, -0.3, -0.12, 0.0, 1e4, robot)))
    cases = {
        'full_hyposea_rigid': lambda: _run_ours(
            SimConfig(actuators='hyposea'), 'drop', args.seconds
        ),
        'full_hyposea_rigid_pinocchio': lambda: _run_ours(
            SimConfig(actuators='hyposea', dynamics='pinocchio'), 'drop', args.seconds
        ),
        'ideal_rigid': lambda: _run_ours(SimConfig(actuators='ideal'), 'drop', args.seconds),
        'flight_hyposea': lambda: _run_ours(SimConfig(actuators='hyposea'), flight, args.seconds),
        'mujoco': lambda: _run_mujoco(robot, args.seconds),
        'node_runner_compiled': lambda: _run_runner('compiled', args.seconds),
        'node_runner_pinocchio': lambda: _run_runner('pinocchio', args.seconds),
    }
    result: dict = {'machine': machine(), 'dt_s': DT, 'sim_seconds': args.seconds}
    rtf: dict[str, float] = {}
    p50: dict[str, float] = {}
    factors: dict[str, list[float]] = {name: [] for name in cases}
    steps: dict[str, list[float]] = {name: [] for name in cases}
    for _ in range(args.repeats):  # interleaved: every case once per round, so load hits all
        for name, run in cases.items():
            factor, times = run()
            factors[name].append(factor)
            steps[name].extend(times)
    for name in cases:
        rtf[name] = statistics.median(factors[name])
        stats = summarize(steps[name])
        # dt / median step time: the factor one uncontended core gives (robust to the load)
        p50[name] = DT / (stats['p50_us'] * 1e-6)
        result[name] = {'rtf_median': rtf[name], 'rtf_from_p50': p50[name], **stats}
    result['ratio_full_over_mujoco'] = rtf['full_hyposea_rigid'] / rtf['mujoco']
    result['ratio_full_over_mujoco_p50'] = p50['full_hyposea_rigid'] / p50['mujoco']
    result['ratio_compiled_over_pinocchio_p50'] = (
        p50['full_hyposea_rigid'] / p50['full_hyposea_rigid_pinocchio']
    )
    result['target_rtf'] = 50.0
    result['meets_target'] = bool(rtf['full_hyposea_rigid'] >= 50.0)
    result['thesis_rtf_estimate'] = 'several hundred steps/s at dt 2 ms: ~0.5-1'
    emit('sim_rtf', result, args.json)


if __name__ == '__main__':
    np.seterr(all='raise')
    main()
