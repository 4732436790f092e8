"""The HypoSEA EKF on jimi_sim data: the controller hopping with HypoSEA actuators.

    python bench/estimator_jimi_sim.py [--json] [--seconds 6] [--robot design]

jimi_control's CentroidalController hops the robot in jimi_sim (physics with the HypoSEA
electromechanics, plant `jimi_sim_hyposea` of jimi_sim.scenarios). Every simulator step
(0.5 ms: the plant's torque loop runs at 2 kHz) the exact actuator state is sampled and turned
into board readings here: encoders rounded to 8192 counts/rev, current noise 0.05 A, 5 % loss
(seeded). The EKF runs with the robot's YAML parameters, which are jimi_sim's true ones; the
truth joint torque is G_je (tau_ee + b_e thetadot_e) from the simulator's state.
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

from jimi_control.controller import CentroidalController, Safety
from jimi_control.gains import offline_gains
from jimi_description.params import load_robot
from jimi_estimator.filters import FilterConfig, HypoSeaFilter, Measurement
from jimi_estimator.smoother import rts_smooth, trajectory_power_flows
from jimi_sim.scenarios import make_plant


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--json', action='store_true')
    parser.add_argument('--seconds', type=float, default=6.0)
    parser.add_argument('--robot', default='design')
    parser.add_argument('--actuator', default='knee')
    parser.add_argument('--tau-ext-rate-std', type=float, default=1000.0, help='[N m/sqrt(s)]')
    args = parser.parse_args()
    robot = load_robot(args.robot)
    p = robot.actuators[args.actuator]
    plant = make_plant('jimi_sim_hyposea', robot)
    ctrl = CentroidalController(robot, offline_gains(hyposea=True))
    ctrl.arm(True)
    rng = np.random.default_rng(5)
    q = 2.0 * math.pi / p.encoder_counts
    rows = []
    sim = plant.sim  # type: ignore[attr-defined]
    original_step = plant._step  # type: ignore[attr-defined]

    def sampling_step(u: dict[str, float]) -> None:
        a = sim.actuator_truth(args.actuator)
        w_e = a.rotor_velocity / p.G_er - p.G_je * a.joint_velocity
        # the voltage applied from this sample to the next (a board reports the duty it
        # applies from the sample on), clamped to the bus as jimi_sim does
        v_a = max(-a.bus_voltage, min(a.bus_voltage, u.get(args.actuator, 0.0)))
        rows.append(
            (
                sim.t,
                a.rotor_angle,
                a.spring_deflection,
                a.motor_current,
                v_a,
                p.G_je * (a.spring_torque + p.b_e * w_e),
                a.rotor_velocity,
            )
        )
        original_step(u)

    plant._step = sampling_step  # type: ignore[attr-defined]
    fallen = ''
    t0 = time.perf_counter()
    for _ in range(round(args.seconds / 1e-3)):
        tau, status = ctrl.step(plant.t, plant.state())
        if status.safety_state != Safety.ARMED:
            fallen = status.safety_reason
            break
        plant.apply(tau, 1e-3)
    sim_wall = time.perf_counter() - t0
    data = np.array(rows)
    keep = rng.random(len(data)) >= 0.05
    keep[:8] = True
    d = data[keep]
    f = HypoSeaFilter(p, FilterConfig(tau_ext_rate_std=args.tau_ext_rate_std))
    steps: list = []
    f.on_step = steps.append
    err, p_el, p_un, w_err = [], [], [], []
    for row in d:
        t, th_r, th_e, i_m, v_a, tau_j, w_r = row
        m = Measurement(
            t, i_m + rng.normal(0, 0.05), round(th_r / q) * q, round(th_e / q) * q, v_a
        )
        e = f.step(m)
        if t > 0.3 and e.power is not None:
            err.append(e.joint_torque - tau_j)
            w_err.append(e.psi[1] - w_r)
            p_el.append(e.power.electrical)
            p_un.append(e.power.unmodelled)
    xs, _ = rts_smooth(steps)
    ts = np.array([s.t for s in steps])
    smoothed = trajectory_power_flows(f.model, ts, xs, np.interp(ts, d[:, 0], d[:, 4]))
    late = ts[1:] > 0.3
    summary = {
        'simulated_s': float(data[-1, 0]) if len(data) else 0.0,
        'fallen': fallen,
        'samples': int(keep.sum()),
        'sample_rate_hz': 1.0 / float(np.median(np.diff(data[:, 0]))),
        'joint_torque_peak_Nm': float(np.abs(data[:, 5]).max()),
        'ekf_joint_torque_rms_Nm': float(np.sqrt(np.mean(np.square(err)))),
        'ekf_rotor_velocity_rms_rad_s': float(np.sqrt(np.mean(np.square(w_err)))),
        'mean_electrical_W': float(np.mean(p_el)),
        'mean_unmodelled_W': float(np.mean(p_un)),
        'unmodelled_over_electrical': float(np.mean(p_un) / np.mean(p_el)),
        'rts_unmodelled_over_electrical': float(
            np.mean(smoothed.unmodelled[late]) / np.mean(smoothed.electrical[late])
        ),
        'sim_wall_s': sim_wall,
    }
    if args.json:
        print(json.dumps(summary))
    else:
        for k, v in summary.items():
            print(f'{k:30s} {v}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
