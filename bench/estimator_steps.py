"""EKF / UKF step time per HypoSEA actuator, and the CPU share of two actuators at 1 kHz.

    python bench/estimator_steps.py [--json] [--seconds 3]

Feeds a seeded simulated hopping record (simulate.py: quantized encoders, current noise, 5 %
loss) sample by sample into HypoSeaFilter, as the hyposea_estimator node does (the ROS
callback overhead is not included). Per-step wall times give median / p99; the CPU share
uses process CPU time (less sensitive to other processes on a shared machine than wall time).
Target: two actuators at 1 kHz with the EKF use under a third of one core.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from jimi_description.params import load_robot
from jimi_estimator.filters import FilterConfig, HypoSeaFilter, Measurement
from jimi_estimator.simulate import simulate


def run(kind: str, ms: list[Measurement], repeats: int) -> dict[str, float]:
    p = load_robot('as_built').actuators['knee']
    walls: list[float] = []
    cpu = 0.0
    for _ in range(repeats):
        f = HypoSeaFilter(p, FilterConfig(kind=kind))
        c0 = time.process_time()
        for m in ms:
            t0 = time.perf_counter_ns()
            f.step(m)
            walls.append((time.perf_counter_ns() - t0) * 1e-3)
        cpu += time.process_time() - c0
    w = np.array(walls)
    cpu_us = cpu / (repeats * len(ms)) * 1e6
    return {
        'median_us': float(np.median(w)),
        'p99_us': float(np.percentile(w, 99)),
        'cpu_us_per_step': cpu_us,
        'two_actuators_1khz_core_fraction': 2 * cpu_us * 1e-6 * 1000.0,
    }


def run_with_messages(ms: list[Measurement], repeats: int) -> dict[str, float]:
    """The node's per-sample work without the executor: deserialize an ActuatorState, convert,
    EKF step, fill a HypoSeaEstimate, serialize it (rclpy serialization, no DDS)."""
    from rclpy.serialization import deserialize_message, serialize_message

    from jimi_estimator.conversions import fill_estimate, measurement_from_state, seconds_to_stamp
    from jimi_msgs.msg import ActuatorState, HypoSeaEstimate  # type: ignore[attr-defined]

    raws = []
    for m in ms:
        msg = ActuatorState()
        seconds_to_stamp(m.t, msg.header.stamp)
        msg.name = 'knee'
        msg.rotor_angle, msg.spring_deflection = m.rotor_angle, m.deflection
        msg.motor_current, msg.applied_voltage = m.current, m.voltage
        msg.rotor_velocity = float('nan')
        raws.append(serialize_message(msg))
    p = load_robot('as_built').actuators['knee']
    cpu = 0.0
    for _ in range(repeats):
        f = HypoSeaFilter(p, FilterConfig(kind='ekf'))
        c0 = time.process_time()
        for raw in raws:
            est = f.step(measurement_from_state(deserialize_message(raw, ActuatorState)))
            out = fill_estimate(HypoSeaEstimate(), 'knee', 0, est, f.params, {}, f.counters)
            serialize_message(out)
        cpu += time.process_time() - c0
    cpu_us = cpu / (repeats * len(raws)) * 1e6
    return {'cpu_us_per_step': cpu_us, 'two_actuators_1khz_core_fraction': 2 * cpu_us * 1e-3}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--json', action='store_true')
    parser.add_argument('--seconds', type=float, default=3.0)
    parser.add_argument('--repeats', type=int, default=2)
    args = parser.parse_args()
    p = load_robot('as_built').actuators['knee']
    r = simulate(p, args.seconds, 'hopping', seed=2)
    ms = [
        Measurement(
            r.stamp[k], r.meas_current[k], r.meas_theta_r[k], r.meas_theta_e[k], r.meas_voltage[k]
        )
        for k in np.flatnonzero(r.received)
    ]
    results = {
        kind: run(kind, ms, args.repeats if kind == 'ekf' else 1) for kind in ('ekf', 'ukf')
    }
    ekf = results['ekf']
    node_like = run_with_messages(ms, args.repeats)
    summary = {
        'ekf_with_messages': node_like,
        'steps': len(ms),
        'ekf': ekf,
        'ukf': results['ukf'],
        'ukf_over_ekf_cpu_ratio': results['ukf']['cpu_us_per_step'] / ekf['cpu_us_per_step'],
        'target_two_ekf_1khz_under_third_core': ekf['two_actuators_1khz_core_fraction'] < 1 / 3,
    }
    if args.json:
        print(json.dumps(summary))
        return 0
    print(f'{len(ms)} steps per run (simulated hopping, 5 % loss)')
    print(
        f'{"filter":6s} {"median us":>10s} {"p99 us":>10s} {"CPU us/step":>12s} '
        f'{"2 x 1 kHz core":>15s}'
    )
    for kind, v in results.items():
        print(
            f'{kind:6s} {v["median_us"]:10.1f} {v["p99_us"]:10.1f} {v["cpu_us_per_step"]:12.1f} '
            f'{v["two_actuators_1khz_core_fraction"]:15.3f}'
        )
    print(
        f'ekf + message (de)serialization and conversion: {node_like["cpu_us_per_step"]:.1f} '
        f'us/step, 2 x 1 kHz = {node_like["two_actuators_1khz_core_fraction"]:.3f} core'
    )
    ok = summary['target_two_ekf_1khz_under_third_core']
    print(f'two EKF actuators at 1 kHz under 1/3 core: {"yes" if ok else "NO"}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
