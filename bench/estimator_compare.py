"""EKF vs UKF vs finite differences vs RTS smoother on the same simulated hopping data.

    python bench/estimator_compare.py [--json] [--seconds 10] [--plots docs/img]

The comparison thesis 6.3 / 6.11 left unwritten. Data: simulate.py 'hopping' (independent
RK4 truth, 8192-count encoders, 0.05 A current noise, 5 % loss), the estimators given the
true parameters. Methods:
- ekf / ukf: HypoSeaFilter (online, causal);
- fd_backward: Table 6.2 4th-order backward differences of the raw encoders on the actual
  stamps (online, causal); deflection = the encoder itself; tau_j = tau_ee + b_e thetadot_e;
- fd_central: Table 6.3 4th-order central differences (offline);
- rts: Rauch-Tung-Striebel smoother over the EKF (offline, 6.2.6).
Errors are RMS against the truth at the received samples after a 0.3 s settling time; CPU is
process time per sample (the smoother's includes its EKF pass).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
import time

import numpy as np

from jimi_description.hyposea import spring_torque
from jimi_description.params import load_robot
from jimi_estimator.filters import FilterConfig, HypoSeaFilter, Measurement
from jimi_estimator.finite_diff import BackwardDifferentiator, central_derivative
from jimi_estimator.simulate import simulate
from jimi_estimator.smoother import rts_smooth

P = load_robot('as_built').actuators['knee']


def rms(a: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(a))))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--json', action='store_true')
    parser.add_argument('--seconds', type=float, default=10.0)
    parser.add_argument('--plots', default='', help='folder for estimation_*.png ("" = none)')
    args = parser.parse_args()
    r = simulate(P, args.seconds, 'hopping', seed=21)
    ks = np.flatnonzero(r.received)
    ms = [
        Measurement(
            r.stamp[k], r.meas_current[k], r.meas_theta_r[k], r.meas_theta_e[k], r.meas_voltage[k]
        )
        for k in ks
    ]
    out: dict[str, dict[str, np.ndarray | float]] = {}
    for kind in ('ekf', 'ukf'):
        f = HypoSeaFilter(P, FilterConfig(kind=kind))
        steps: list = []
        if kind == 'ekf':
            f.on_step = steps.append
        c0 = time.process_time()
        est = [f.step(m) for m in ms]
        cpu = (time.process_time() - c0) / len(ms)
        out[kind] = {
            'tau_j': np.array([e.joint_torque for e in est]),
            'w_r': np.array([e.psi[1] for e in est]),
            'th_e': np.array([e.x[3] for e in est]),
            'cpu': cpu,
        }
        if kind == 'ekf':
            c0 = time.process_time()
            xs, _ = rts_smooth(steps)
            cpu_s = cpu + (time.process_time() - c0) / len(ms)
            w_r = xs[:, 1] / P.I_r
            w_j = xs[:, 2] / P.I_j
            tau_ee = spring_torque(xs[:, 3], P)
            out['rts'] = {
                'tau_j': P.G_je * (tau_ee + P.b_e * (w_r / P.G_er - P.G_je * w_j)),
                'w_r': w_r,
                'th_e': xs[:, 3],
                'cpu': cpu_s,
            }
    t = r.stamp[ks]
    th_r, th_e = r.meas_theta_r[ks], r.meas_theta_e[ks]
    # backward (online)
    c0 = time.process_time()
    bd_r, bd_e = BackwardDifferentiator(1, 4), BackwardDifferentiator(1, 4)
    w_r_b = np.zeros(ks.size)
    w_e_b = np.zeros(ks.size)
    for n in range(ks.size):
        a = bd_r.push(t[n], th_r[n])
        b = bd_e.push(t[n], th_e[n])
        w_r_b[n] = 0.0 if a is None else float(a)
        w_e_b[n] = 0.0 if b is None else float(b)
    tau_b = P.G_je * (spring_torque(th_e, P) + P.b_e * w_e_b)
    out['fd_backward'] = {
        'tau_j': tau_b,
        'w_r': w_r_b,
        'th_e': th_e,
        'cpu': (time.process_time() - c0) / ks.size,
    }
    c0 = time.process_time()
    w_r_c = central_derivative(t, th_r, 1, 4)
    w_e_c = central_derivative(t, th_e, 1, 4)
    tau_c = P.G_je * (spring_torque(th_e, P) + P.b_e * w_e_c)
    out['fd_central'] = {
        'tau_j': tau_c,
        'w_r': w_r_c,
        'th_e': th_e,
        'cpu': (time.process_time() - c0) / ks.size,
    }
    truth = {
        'tau_j': r.joint_torque[ks],
        'w_r': r.x[ks, 1] / P.I_r,
        'th_e': r.x[ks, 3],
    }
    keep = t > 0.3
    table = {
        name: {
            'joint_torque_rms_Nm': rms((v['tau_j'] - truth['tau_j'])[keep]),
            'rotor_velocity_rms_rad_s': rms((v['w_r'] - truth['w_r'])[keep]),
            'deflection_rms_rad': rms((v['th_e'] - truth['th_e'])[keep]),
            'cpu_us_per_sample': float(v['cpu']) * 1e6,
        }
        for name, v in out.items()
    }
    if args.plots:
        import matplotlib

        matplotlib.use('Agg')
        import matplotlib.pyplot as plt

        folder = Path(args.plots)
        folder.mkdir(parents=True, exist_ok=True)
        window = (t > 2.0) & (t < 2.5)
        fig, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
        for ax, key, label in zip(
            axes,
            ('tau_j', 'w_r', 'th_e'),
            ('joint torque error [N m]', 'rotor velocity error [rad/s]', 'deflection error [rad]'),
            strict=True,
        ):
            for name in ('fd_backward', 'fd_central', 'ekf', 'ukf', 'rts'):
                ax.plot(t[window], (out[name][key] - truth[key])[window], lw=0.7, label=name)
            ax.set_ylabel(label)
        axes[0].legend(ncol=5, fontsize=8)
        axes[-1].set_xlabel('t [s]')
        fig.tight_layout()
        fig.savefig(folder / 'estimation_errors.png', dpi=90)
        plt.close(fig)
        fig, ax = plt.subplots(figsize=(10, 3.5))
        ax.plot(t[window], truth['tau_j'][window], 'k', lw=1.5, label='truth')
        for name in ('fd_backward', 'ekf', 'rts'):
            ax.plot(t[window], out[name]['tau_j'][window], lw=0.8, label=name)
        ax.set_ylabel('joint torque [N m]')
        ax.set_xlabel('t [s]')
        ax.legend()
        fig.tight_layout()
        fig.savefig(folder / 'estimation_joint_torque.png', dpi=90)
        plt.close(fig)
    if args.json:
        print(json.dumps({'samples': int(ks.size), 'methods': table}))
        return 0
    print(f'{ks.size} samples, {args.seconds:g} s simulated hopping')
    print(
        f'{"method":12s} {"tau_j RMS Nm":>13s} {"w_r RMS rad/s":>14s} {"th_e RMS rad":>13s} '
        f'{"CPU us/sample":>14s}'
    )
    for name, v in table.items():
        print(
            f'{name:12s} {v["joint_torque_rms_Nm"]:13.4f} {v["rotor_velocity_rms_rad_s"]:14.3f} '
            f'{v["deflection_rms_rad"]:13.2e} {v["cpu_us_per_sample"]:14.1f}'
        )
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
