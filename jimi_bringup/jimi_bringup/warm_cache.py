"""Compile (or load) every numba cache of the suite once: `python -m jimi_bringup.warm_cache`.

scripts/setup.sh runs it, so that no node or test spends seconds compiling its 1 kHz path
under a timeout (the on-disk caches then load in ~0.1 s per module).
"""

from __future__ import annotations

import time

from jimi_control import warm_up as control_warm_up
from jimi_control.gains import PARAMETERS, ControlGains
from jimi_description.params import load_robot
from jimi_estimator import warm_up as estimator_warm_up
from jimi_sim.physics.warm_cache import main as warm_simulator


def main() -> None:
    """Run each compiled path once (the nodes' own warm-ups); print how long it took."""
    start = time.perf_counter()
    warm_simulator()
    robot = load_robot('design')
    gains = ControlGains.from_dict({name: spec.default for name, spec in PARAMETERS.items()})
    control_warm_up.controller(robot, gains)
    for params in robot.actuators.values():
        estimator_warm_up.hyposea(params)
    estimator_warm_up.robot_state(robot)
    print(f'numba caches ready in {time.perf_counter() - start:.2f} s')


if __name__ == '__main__':
    main()
