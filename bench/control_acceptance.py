"""The centroidal controller's acceptance in closed loop, in-process (jimi_sim.scenarios).

    python bench/control_acceptance.py [--quick] [--json]

Every row is one `python -m jimi_sim.scenarios <scenario> ...` run (deterministic: no
real-time QP deadline, so the figures do not depend on the machine's load), on two plants
with ideal torque actuators, `harness` (the controller package's own rigid-contact simulator)
and `jimi_sim`, and the HypoSEA rows on `jimi_sim_hyposea` (jimi_sim's electromechanics, the
torque loop at 2 kHz on the exact actuator state, `jimi_control.gains.SEA_GAINS`, the foot
sliding where sticking would leave the cone). Ground-truth
state, rigid ground, mu 0.8, 1 kHz control. Per row: its criterion, `met`, and the scenario's
figures: hops, fallen, apex mean/std [m], cone violations (all, and after hop 10: the first
hops settle from the drop), on the HypoSEA rows the foot's slides (count and largest distance
[mm], whole run and after hop 10; median distance [mm]), mean speed [m/s], hop speeds after
a push, final CoM x [m].
The delay rows give the torque transport delay [ms] the loop still hops with (the latency
budget of the over-DDS chain, docs/CONTROL.md).
--quick: design robot, jimi_sim plant only, no HypoSEA or delay rows.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
import os
import sys
import time
from typing import Any

from jimi_sim import scenarios

sys.path.insert(0, os.path.dirname(__file__))
from common import emit, machine

Row = tuple[str, Callable[[str], dict[str, Any]], Callable[[dict[str, Any]], bool]]

KEEP = (
    'hops',
    'fallen',
    'apex_mean',
    'apex_std',
    'cone_violations',
    'cone_violations_after_hop_10',
    'slips',
    'slips_after_hop_10',
    'slip_max_mm',
    'slip_max_mm_after_hop_10',
    'slip_median_mm',
    'qp_failures',
    'mean_speed',
    'hop_speeds_after_push',
    'hops_to_recover',
    'final_x',
)


def ideal_rows(quick: bool) -> list[Row]:
    """(name, run on a plant, criterion) of the ideal-actuator acceptance items."""

    def in_place(robot: str, hops: int, scale: float = 1.0) -> Callable[[str], dict[str, Any]]:
        return lambda plant: scenarios.hop_in_place(plant, robot, hops, scale)

    def hopped(n: int) -> Callable[[dict[str, Any]], bool]:
        return lambda r: r['hops'] >= n and not r['fallen']

    rows: list[Row] = [
        ('hop_in_place_design_100', in_place('design', 100), hopped(100)),
        ('apex_0.10', lambda p: scenarios.apex(p, 'design', 0.10), lambda r: r['within_10pct']),
        ('speed_0.5', lambda p: scenarios.speed(p, 'design', 0.5), lambda r: r['within_0.1']),
        (
            'push_5Ns',
            lambda p: scenarios.push(p, 'design', 5.0),
            lambda r: r['recovered_within_5'],
        ),
    ]
    if quick:
        return rows
    return [
        *rows,
        ('hop_in_place_as_built_100', in_place('as_built', 100), hopped(100)),
        ('apex_0.05', lambda p: scenarios.apex(p, 'design', 0.05), lambda r: r['within_10pct']),
        ('apex_0.15', lambda p: scenarios.apex(p, 'design', 0.15), lambda r: r['within_10pct']),
        ('speed_1.1', lambda p: scenarios.speed(p, 'design', 1.1), lambda r: r['within_0.1']),
        ('model_minus_10pct_50', in_place('design', 50, 0.9), hopped(50)),
        ('model_plus_10pct_50', in_place('design', 50, 1.1), hopped(50)),
        ('step_up_0.10', lambda p: scenarios.step_up(p, 'design'), lambda r: r['crossed_step']),
    ]


def hyposea_rows() -> list[Row]:
    """The HypoSEA acceptance items (jimi_sim_hyposea plant)."""
    return [
        (
            'hop_in_place_design_100',
            lambda p: scenarios.hop_in_place(p, 'design', 100),
            lambda r: r['hops'] >= 100 and not r['fallen'],
        ),
        (
            'hop_in_place_as_built_100',
            lambda p: scenarios.hop_in_place(p, 'as_built', 100),
            lambda r: r['hops'] >= 100 and not r['fallen'],
        ),
        ('speed_0.5', lambda p: scenarios.speed(p, 'design', 0.5), lambda r: r['within_0.1']),
    ]


def run_row(row: Row, plant: str) -> dict[str, Any]:
    """One row on one plant: met, its figures and the wall time it took [s]."""
    _, fn, criterion = row
    start = time.perf_counter()
    result = fn(plant)
    out: dict[str, Any] = {'met': bool(criterion(result))}
    out |= {k: result[k] for k in KEEP if k in result}
    out['wall_s'] = round(time.perf_counter() - start, 1)
    return out


def delay_margin(delays_ms: list[int]) -> dict[str, Any]:
    """Hops (12 asked) with the torques delayed by each number of 1 ms periods (jimi_sim)."""
    out: dict[str, Any] = {}
    for d in delays_ms:
        r = scenarios.hop_in_place('jimi_sim', 'design', 12, delay=d)
        out[f'{d}_ms'] = {'hops': r['hops'], 'fallen': r['fallen']}
    held = [d for d in delays_ms if not out[f'{d}_ms']['fallen']]
    out['largest_delay_hopping_ms'] = max(held) if held else None
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--quick', action='store_true', help='design, jimi_sim, four rows')
    ap.add_argument('--json', action='store_true')
    args = ap.parse_args()
    plants = ['jimi_sim'] if args.quick else ['harness', 'jimi_sim']
    result: dict[str, Any] = {'machine': machine()}
    for plant in plants:
        result[plant] = {
            name: run_row((name, fn, ok), plant) for name, fn, ok in ideal_rows(args.quick)
        }
    if not args.quick:
        result['jimi_sim_hyposea'] = {
            name: run_row((name, fn, ok), 'jimi_sim_hyposea') for name, fn, ok in hyposea_rows()
        }
        result['delay_margin_jimi_sim'] = delay_margin([2, 3, 4, 5, 6])
    done = [v for plant in (*plants, 'jimi_sim_hyposea') for v in result.get(plant, {}).values()]
    result['rows_met'] = f'{sum(r["met"] for r in done)} of {len(done)}'
    emit('control_acceptance', result, args.json)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
