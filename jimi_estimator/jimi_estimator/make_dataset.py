"""Write a reproducible simulated ActuatorState bag (MCAP) for identification and acceptance.

    python -m jimi_estimator.make_dataset OUT_BAG [--duration 60] [--seed 3] [--scenario bench]

The true parameters (TRUE_DEVIATION) differ from the as_built YAML the estimator is given;
noise, quantization and 5 % packet loss come from simulate.SensorNoise. The truth is saved
beside the bag as OUT_BAG.truth.npz (parameters and signals) so tests can compare.
"""

from __future__ import annotations

import argparse
from collections.abc import Iterator, Sequence
from dataclasses import replace
from pathlib import Path
import sys
from typing import Any

import numpy as np

from jimi_description.hyposea import spring_torque
from jimi_description.params import PHI_NAMES, HypoSeaParams, load_robot
from jimi_estimator.bag_io import StateSample, write_actuator_bag
from jimi_estimator.simulate import SensorNoise, SimResult, simulate

TRUE_DEVIATION = {
    'R_m': 2.9,  # +10 % (warm winding)
    'L_m': 3.0e-3,
    'K_T': 0.285,  # -5 %
    'I_r': 1.35e-4,  # +12.5 %
    'I_j': 6.0e-3,
    'b_r': 3.0e-4,  # +50 %
    'b_e': 0.025,
    'b_j': 0.10,  # +25 %
    'K_e': 42000.0,  # +7.7 %
    'l_p': 0.036,  # -10 %
}
"""True actuator parameters of the dataset (the estimator is given the as_built YAML)."""


def true_params(base: HypoSeaParams) -> HypoSeaParams:
    """The dataset's true parameters."""
    changes: dict[str, Any] = dict(TRUE_DEVIATION)
    return replace(base, **changes)


def samples(r: SimResult, p: HypoSeaParams) -> Iterator[StateSample]:
    """The received board packets of a simulation as ActuatorState samples."""
    for k in np.flatnonzero(r.received):
        th_r, th_e = float(r.meas_theta_r[k]), float(r.meas_theta_e[k])
        yield StateSample(
            t=float(r.stamp[k]) + 100.0,  # bag time starts at 100 s
            sequence=int(k),
            rotor_angle=th_r,
            spring_deflection=th_e,
            joint_angle=(th_r / p.G_er - th_e) / p.G_je,
            spring_torque=float(spring_torque(th_e, p)),
            motor_current=float(r.meas_current[k]),
            bus_voltage=float(r.meas_bus_voltage[k]),
            applied_duty=float(r.duty[k]),
        )


def make_dataset(
    out: Path, duration: float = 60.0, seed: int = 3, scenario: str = 'bench'
) -> Path:
    """Simulate the knee actuator and write the bag; returns the truth .npz path."""
    prior = load_robot('as_built').actuators['knee']
    truth = true_params(prior)
    r = simulate(truth, duration, scenario, seed=seed, noise=SensorNoise(loss=0.05))
    # The board reports its spring torque through the *calibrated* (prior) curve.
    write_actuator_bag(out, {'knee': samples(r, prior)})
    truth_path = out.with_name(out.name + '.truth.npz')
    np.savez(
        truth_path,
        names=np.array(PHI_NAMES),
        values=np.array([getattr(truth, n) for n in PHI_NAMES]),
        t=r.t + 100.0,
        joint_torque=r.joint_torque,
        x=r.x,
        tau_ext=r.tau_ext,
        v_a=r.v_a,
    )
    return truth_path


def main(argv: Sequence[str] | None = None) -> int:
    """CLI."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('out', help='bag folder to create')
    parser.add_argument('--duration', type=float, default=60.0, help='[s]')
    parser.add_argument('--seed', type=int, default=3)
    parser.add_argument('--scenario', choices=('bench', 'hopping'), default='bench')
    args = parser.parse_args(argv)
    truth = make_dataset(Path(args.out), args.duration, args.seed, args.scenario)
    print(f'wrote {args.out} and {truth}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
