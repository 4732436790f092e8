"""Robot identification acceptance: robots it never saw, identified from harness and hopping.

    python bench/robot_sysid_acceptance.py [--json] [--sets 3] [--quick]

For each set (seed 1, 2, ...): true parameters drawn around as_built (HypoSEA values +-30 %,
link masses and inertias +-15 %, jimi_bringup.sysid_experiments.random_truth); 20 s hung in
the harness under sysid_exciter's multisine and 8 s hopping under the centroidal controller,
read through jimi_sim's board and Vicon sensor models; robot_sysid.identify_robot with the
as_built prior. Figures: per parameter the largest |relative error| over the sets, and how
many sets reported it as not separated (the YAML then keeps the prior); the limits of the
acceptance beside them.
"""

from __future__ import annotations

import argparse
import time

from common import emit
import numpy as np

from jimi_bringup.sysid_experiments import harness_record, hopping_record, random_truth
from jimi_description.params import load_robot
from jimi_estimator.robot_sysid import identify_robot

ACTUATOR_LIMITS = {
    'R_m': 0.05,
    'K_T': 0.05,
    'b_r': 0.05,
    'b_j': 0.05,
    'K_e': 0.05,
    'l_p': 0.05,
    'I_r': 0.10,
    'L_m': 0.10,
    'b_e': 0.10,
}
LINK_LIMITS = {'mass': 0.03, 'inertia': 0.10}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--json', action='store_true')
    parser.add_argument('--sets', type=int, default=3, help='random parameter sets')
    parser.add_argument('--quick', action='store_true', help='one set')
    args = parser.parse_args()
    sets = 1 if args.quick else args.sets
    prior = load_robot('as_built')
    worst: dict[str, float] = {}
    flagged: dict[str, int] = {}
    hops, identify_s = [], []
    for seed in range(1, sets + 1):
        truth = random_truth(prior, np.random.default_rng(seed))
        harness = harness_record(truth, prior, 20.0, seed=seed)
        hopping, n = hopping_record(truth, prior, 8.0, seed=seed + 100)
        hops.append(n)
        start = time.perf_counter()
        result = identify_robot([harness, hopping], prior)
        identify_s.append(time.perf_counter() - start)
        pairs = [
            (f'{name}.{k}', v, getattr(truth.actuators[name], k))
            for name, values in result.actuators.items()
            for k, v in values.items()
        ]
        pairs += [
            (f'{name}.{k}', v, getattr(getattr(truth, name), k))
            for name, values in result.links.items()
            for k, v in values.items()
        ]
        for key, value, true in pairs:
            worst[key] = max(worst.get(key, 0.0), abs(value / true - 1.0))
            flagged[key] = flagged.get(key, 0) + (key in result.unseparated)
    out: dict[str, object] = {
        'sets': sets,
        'hops_per_hopping_record': hops,
        'identify_s': [round(s, 1) for s in identify_s],
    }
    for key in sorted(worst):
        param = key.split('.')[1]
        limit = ACTUATOR_LIMITS.get(param, LINK_LIMITS.get(param))
        out[key] = {
            'max_err_pct': round(100.0 * worst[key], 2),
            'limit_pct': round(100.0 * limit, 1) if limit is not None else None,
            'not_separated_sets': flagged[key],
        }
    emit('robot_sysid_acceptance', out, args.json)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
