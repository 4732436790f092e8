"""Compile (or load) the numba cache of the simulator's derivative: `python -m` this once.

scripts/setup.sh runs it, so that no simulator node or test compiles under a timeout.
"""

from __future__ import annotations

import time

from jimi_description.params import load_robot
from jimi_sim.physics import ContactMode, SimConfig, Simulator


def main() -> None:
    """Step every mode once with both actuator models; print how long it took."""
    start = time.perf_counter()
    for actuators in ('ideal', 'hyposea'):
        sim = Simulator(load_robot('design'), SimConfig(actuators=actuators))
        sim.reset('drop')
        sim.step({'hip': 0.0, 'knee': 0.0})
        for mode in ContactMode:
            sim._deriv(sim.x, mode)
    print(f'jimi_sim.physics.compiled ready in {time.perf_counter() - start:.2f} s')


if __name__ == '__main__':
    main()
