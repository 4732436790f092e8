"""Pure simulator core of JIMI (no rclpy): hybrid rigid-body dynamics + HypoSEA actuators.

Stable public API (other packages build on it)::

    from jimi_description.params import load_robot
    from jimi_sim.physics import Simulator, SimConfig

    sim = Simulator(load_robot('design'), SimConfig(dt=1e-3, contact='rigid', actuators='ideal'))
    sim.reset('drop')                     # a named state of jimi_sim/config/initial_states.yaml,
                                          # or a SimState(q, v, contact, actuators)
    for _ in range(1000):
        sim.step({'hip': 0.0, 'knee': 5.0})   # ideal: joint torques [N m]
    sim.t, sim.q, sim.v                   # time [s]; model coordinates (jimi_description.model)
    sim.in_contact, sim.grf               # stance?; ground force on the foot, world (F_x, F_z) [N]
    sim.events                            # ContactEvent: touch-down / lift-off / friction / slip
    sim.energies()                        # Energies: kinetic, potential, spring, inductor, ...
    sim.robot_state()                     # RobotStateData: the fields of jimi_msgs/RobotState
    sim.actuator_truth('knee')            # ActuatorTruth: i_m, theta_r, theta_e, tau_ee, ...
    sim.push(20.0, 0.0, duration=0.0)     # impulse [N s] (or force [N] over a duration [s])
    sim.friction_report, sim.fallen, sim.zeno_steps, sim.state()   # reports; a SimState to reset
    sim.slips                             # SlipEpisode: start, duration, distance (friction_slip)

SimConfig (all SI): dt (1e-3 s), substeps, contact 'rigid' | 'soft', actuators 'ideal' (u = joint
torques [N m]) | 'hyposea' (u = motor voltage [V] or duty [-1, 1], hyposea_input), friction_slip
(simulate sliding outside the cone, else report only), joint_friction, terrain (boxes), supply
(regeneration on/off, bus capacitance), sensors (SensorConfig, see jimi_sim.physics.sensors),
seed, dynamics 'compiled' (default: the RK4 step in numba, physics/compiled.py) | 'pinocchio'.
Bad values raise SimConfigError naming the setting, value and range.

Physics: Pinocchio ABA / Minv on the model of jimi_description.build_model (the reference; the
default compiled derivative writes the same equations out and is tested equal to it); stance by the
Lagrange multipliers of (3.34) (Baumgarte-stabilized), touch-down located by Brent root
finding to ~1e-14 s then the impact map (3.43), lift-off when the vertical GRF stops pushing,
friction-cone check on every stance force and impact impulse (reported as events and in
`friction_report`), viscous joint friction b_j; HypoSEA: RL motor with back-EMF, rotor inertia,
gear ratio G_er / G_je, spring (4.4), viscous b_r / b_e and smoothed dry rotor friction, a bus
that can or cannot sink regenerated current. Energies and dissipation are integrated with the
state so `Energies.balance` stays constant. Only the point foot collides with the ground (as in
the thesis): a knee, hip or head below the terrain is reported as a FALL event (`fallen`).

Around the core: physics.sensors.SensorSuite (encoders, current noise, status loss/jitter,
Vicon latency/noise/occlusion/backboard tilt), physics.board.BoardFirmware (the driver's command
gate + the board loops), jimi_sim.runner.SimRunner (what the `simulator` node steps) and
jimi_sim.emulation (the physics behind the UDP board / Vicon emulators).
"""

from jimi_sim.physics.config import (
    BACKBOARD_TILT,
    Box,
    SensorConfig,
    SimConfig,
    SupplyConfig,
    TerrainConfig,
)
from jimi_sim.physics.simulator import Simulator, load_initial_states
from jimi_sim.physics.slips import SlipEpisode, slip_episodes
from jimi_sim.physics.types import (
    ActuatorTruth,
    ContactEvent,
    ContactMode,
    Energies,
    EventKind,
    Powers,
    RobotStateData,
    SimState,
)

__all__ = [
    'BACKBOARD_TILT',
    'ActuatorTruth',
    'Box',
    'ContactEvent',
    'ContactMode',
    'Energies',
    'EventKind',
    'Powers',
    'RobotStateData',
    'SensorConfig',
    'SimConfig',
    'SimState',
    'Simulator',
    'SlipEpisode',
    'SupplyConfig',
    'TerrainConfig',
    'load_initial_states',
    'slip_episodes',
]
