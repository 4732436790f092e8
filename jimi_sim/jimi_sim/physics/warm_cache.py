"""Compile (or load) the numba cache of the simulator's derivative: `python -m` this once.

scripts/setup.sh runs it, so that no simulator node or test compiles under a timeout. The
emulators call `warm_up` when they are built: loading the cache at the first physics step
(~0.3 s) would stall every board's status stream right when the robot is unpaused.
"""

from __future__ import annotations

import time

from jimi_description.params import RobotParams, load_robot
from jimi_sim.physics import ContactMode, SimConfig, Simulator


def warm_up(robot: RobotParams, config: SimConfig) -> None:
    """Step a throwaway simulator of this configuration once, in every contact mode."""
    sim = Simulator(robot, config)
    sim.reset('drop')
    sim.step(dict.fromkeys(robot.actuators, 0.0))
    for mode in ContactMode:
        sim.plant.deriv(sim.x, mode)


def main() -> None:
    """Step every mode once with both actuator models; print how long it took."""
    start = time.perf_counter()
    for actuators in ('ideal', 'hyposea'):
        warm_up(load_robot('design'), SimConfig(actuators=actuators))
    print(f'jimi_sim.physics.compiled ready in {time.perf_counter() - start:.2f} s')


if __name__ == '__main__':
    main()
