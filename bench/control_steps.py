"""Control step timing: stance (dynamics + QP), flight (dynamics + inverse dynamics), full step.

    python bench/control_steps.py [--json] [--robot design] [--seconds 6]

States come from a closed-loop harness run (real hopping states); each phase's steps are then
re-timed on the recorded states with a fresh controller. Target: p99 < 0.5 ms.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from jimi_control.controller import CentroidalController, EstimatedState
from jimi_control.dynamics import RobotDynamics
from jimi_control.flight import flight_torques
from jimi_control.phase import Phase
from jimi_control.stance_qp import StanceQP, StanceTargets, build_qp
from jimi_description.params import load_robot
from jimi_sim.scenarios import CONTROL_DT, HarnessPlant


def record(robot_name: str, seconds: float) -> list[tuple[int, EstimatedState]]:
    robot = load_robot(robot_name)
    plant = HarnessPlant(robot)
    ctrl = CentroidalController(robot)
    ctrl.arm(True)
    states = []
    for _ in range(round(seconds / CONTROL_DT)):
        st = plant.state()
        tau, status = ctrl.step(plant.t, st)
        states.append((status.phase, st))
        plant.apply(tau, CONTROL_DT)
    return states


def stats(samples: list[float]) -> dict[str, float]:
    a = np.asarray(samples) * 1e3
    return {
        'n': len(a),
        'p50_ms': float(np.percentile(a, 50)),
        'p99_ms': float(np.percentile(a, 99)),
        'max_ms': float(a.max()),
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument('--json', action='store_true')
    ap.add_argument('--robot', default='design')
    ap.add_argument('--seconds', type=float, default=6.0)
    args = ap.parse_args()
    robot = load_robot(args.robot)
    states = record(args.robot, args.seconds)
    dyn = RobotDynamics(robot)
    qp = StanceQP(time_limit=1.0)
    limit = np.array([100.0, 100.0])
    t_stance, t_qp, t_flight, t_snap = [], [], [], []
    for phase, st in states:
        t0 = time.perf_counter()
        snap = dyn.snapshot(st.q, st.v)
        t1 = time.perf_counter()
        t_snap.append(t1 - t0)
        if phase == Phase.STANCE:
            targets = StanceTargets(grf_z=250.0, com_torque=2.0, mu=0.56, torque_limit=limit)
            t2 = time.perf_counter()
            qp.solve_qp(build_qp(snap, targets))
            t3 = time.perf_counter()
            t_qp.append(t3 - t2)
            t_stance.append(t3 - t0)
        else:
            flight_torques(snap, np.array([1.0, -2.0]), limit)
            t_flight.append(time.perf_counter() - t0)
    # the whole controller step (safety, phase machine, targets, QP/ID, status)
    ctrl = CentroidalController(robot)
    ctrl.arm(True)
    t_full_stance, t_full_flight = [], []
    for _phase, st in states:
        t0 = time.perf_counter()
        _, status = ctrl.step(st.stamp, st)
        (t_full_stance if status.phase == Phase.STANCE else t_full_flight).append(
            time.perf_counter() - t0
        )
    rows = {
        'snapshot (Pinocchio terms)': stats(t_snap),
        'stance QP build+solve': stats(t_qp),
        'stance step (dynamics + QP)': stats(t_stance),
        'flight step (dynamics + ID)': stats(t_flight),
        'controller.step, stance': stats(t_full_stance),
        'controller.step, flight': stats(t_full_flight),
    }
    out = {
        'rows': rows,
        'stance_p99_ms': rows['stance step (dynamics + QP)']['p99_ms'],
        'flight_p99_ms': rows['flight step (dynamics + ID)']['p99_ms'],
        'target_p99_ms': 0.5,
        'stance_p99_over_target': rows['stance step (dynamics + QP)']['p99_ms'] / 0.5,
    }
    if args.json:
        print(json.dumps(out))
        return
    print(f'{"step":32s} {"n":>6s} {"p50 ms":>8s} {"p99 ms":>8s} {"max ms":>8s}')
    for name, r in rows.items():
        print(f'{name:32s} {r["n"]:6d} {r["p50_ms"]:8.3f} {r["p99_ms"]:8.3f} {r["max_ms"]:8.3f}')
    print('target: p99 < 0.5 ms')


if __name__ == '__main__':
    main()
