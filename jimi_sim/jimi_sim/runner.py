"""The simulator node's core without ROS: physics + emulated boards + sensors + bookkeeping.

`SimRunner` owns a Simulator, one BoardFirmware per actuator (the driver's command gate and
the board loops, see physics/board.py) and a SensorSuite. The node feeds it commands and
service requests and publishes what `step()` returns. Time is the simulator's own [s].

Actuator models:
- 'hyposea': boards turn commands into PWM duties that drive the electromechanical model.
- 'ideal': the gate is the same; the joint torque is the setpoint for MODE_JOINT_TORQUE,
  G_je G_er K_T i for MODE_CURRENT, and the quasi-static motor torque
  G_je G_er K_T (v - K_T thetadot_r) / R_m for MODE_VOLTAGE / MODE_DUTY (at the nominal bus).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
import math

from jimi_description.params import ACTUATOR_NAMES, RobotParams
from jimi_hardware.protocol import Mode
from jimi_hardware.safety import CommandRequest
from jimi_sim.errors import SimConfigError, SimError
from jimi_sim.physics.board import MODE_JOINT_TORQUE, BoardFirmware, BoardOutput
from jimi_sim.physics.config import SimConfig
from jimi_sim.physics.sensors import SensorSuite, StatusReading, ViconReading
from jimi_sim.physics.simulator import Simulator
from jimi_sim.physics.types import ActuatorTruth, ContactEvent

VALID_MODES = (*(int(m) for m in Mode), MODE_JOINT_TORQUE)


@dataclass
class StepOutput:
    """What one step produced for publication."""

    t: float  # sim time after the step [s]
    status: dict[str, StatusReading] = field(default_factory=dict)  # due and not lost
    status_due: bool = False
    vicon: list[ViconReading] = field(default_factory=list)
    events: list[ContactEvent] = field(default_factory=list)
    board: dict[str, BoardOutput] = field(default_factory=dict)


@dataclass
class RunnerCounters:
    """Counters reported on diagnostics."""

    steps: int = 0
    commands: int = 0
    rejected_commands: int = 0  # unknown actuator, unknown mode, non-finite values
    resets: int = 0
    pushes: int = 0
    last_rejection: str = ''


class SimRunner:
    """Simulation + boards + sensors for the `simulator` node (and the board emulator)."""

    def __init__(
        self,
        robot: RobotParams,
        config: SimConfig,
        initial_state: str = 'standing',
        command_timeout: float = 0.05,
        clamp: bool = False,
        armed: bool = True,
    ) -> None:
        """Build everything; refuse bad settings naming them (SimConfigError)."""
        if config.actuators == 'hyposea':
            config = replace(config, hyposea_input='duty')
        missing = [n for n in ACTUATOR_NAMES if n not in robot.actuators]
        if missing:
            raise SimConfigError(f'robot {robot.name!r} has no actuator parameters for {missing}')
        if not 1e-4 <= command_timeout <= 10.0:
            raise SimConfigError(
                f'command_timeout = {command_timeout} is out of range: allowed [0.0001, 10]'
            )
        self.sim = Simulator(robot, config)
        self.sensors = SensorSuite(self.sim, config.sensors, config.seed)
        self.boards = {
            n: BoardFirmware(robot.actuators[n], command_timeout, clamp, armed=armed)
            for n in ACTUATOR_NAMES
        }
        self.hyposea = config.actuators == 'hyposea'
        self.counters = RunnerCounters()
        self._truth_key: tuple[int, int] = (-1, -1)
        self._truth_cache: dict[str, ActuatorTruth] = {}
        self.paused = False
        self._event_index = 0
        self.initial_state = initial_state
        self.reset(initial_state)

    # -- inputs ------------------------------------------------------------------------------
    def command(self, name: str, request: CommandRequest) -> bool:
        """Take an ActuatorCommand for `name` (received stamped in sim time); False = refused."""
        values = (request.setpoint, request.max_current, request.max_duty, request.max_voltage)
        reason = ''
        if name not in self.boards:
            reason = f'unknown actuator {name!r}; allowed {list(self.boards)}'
        elif request.mode not in VALID_MODES:
            reason = f'unknown mode {request.mode}; allowed {list(VALID_MODES)}'
        elif not all(math.isfinite(v) for v in values):
            reason = f'non-finite command values {values}'
        if reason:
            self.counters.rejected_commands += 1
            self.counters.last_rejection = reason
            return False
        self.counters.commands += 1
        self.boards[name].set_command(request)
        return True

    def set_estop(self, active: bool) -> None:
        """Latch or release the e-stop on every board (release does not re-arm)."""
        for board in self.boards.values():
            board.safety.set_estop(active)

    def arm(self, enable: bool) -> tuple[bool, str]:
        """Arm or disarm every board; (success, message)."""
        results = [b.safety.arm(enable, calibrated=True) for b in self.boards.values()]
        ok = all(r[0] for r in results)
        return ok, '; '.join(f'{n}: {r[1]}' for n, r in zip(self.boards, results, strict=True))

    def reset(self, initial_state: str = '') -> None:
        """Reset the simulation to a named initial state ('' = the configured default)."""
        self.sim.reset(initial_state or self.initial_state)
        self.sensors.reset()
        for board in self.boards.values():
            board.command = None
        self._event_index = 0
        self.counters.resets += 1

    def try_reset(self, initial_state: str) -> tuple[bool, str]:
        """The ~/reset service: (success, message); a bad name leaves the simulation as is."""
        try:
            self.reset(initial_state)
        except SimError as exc:
            return False, str(exc)
        return True, f'reset to {initial_state or self.initial_state}'

    def try_push(self, fx: float, fz: float, duration: float, delay: float) -> tuple[bool, str]:
        """The ~/push service: (success, message)."""
        try:
            self.push(fx, fz, duration, delay)
        except SimError as exc:
            return False, str(exc)
        return True, 'push scheduled'

    def calibrate(self, names: list[str]) -> tuple[bool, str, list[float]]:
        """The driver's calibrate service: simulated encoders need no offsets (zeros)."""
        names = names or list(self.boards)
        unknown = [n for n in names if n not in self.boards]
        if unknown:
            return False, f'unknown actuators {unknown}; allowed {list(self.boards)}', []
        return True, 'simulated encoders are exact: zero offsets', [0.0] * len(names)

    def push(self, fx: float, fz: float, duration: float, delay: float) -> None:
        """Schedule a push on the torso (impulse [N s] if duration is 0, else force [N])."""
        self.sim.push(fx, fz, duration, delay)
        self.counters.pushes += 1

    # -- stepping ----------------------------------------------------------------------------
    def _ideal_torque(self, name: str, out: BoardOutput) -> float:
        p = self.sim.robot.actuators[name]
        board = self.boards[name]
        command = board.command
        if out.mode == Mode.DISABLED or command is None:
            return 0.0
        gear = p.G_je * p.G_er
        if out.mode == MODE_JOINT_TORQUE:
            bound = gear * p.K_T * p.max_current
            return max(-bound, min(bound, command.setpoint))
        if out.mode == Mode.CURRENT:
            i = max(-p.max_current, min(p.max_current, command.setpoint))
            return gear * p.K_T * i
        w_r = gear * self.sim.actuator_truth(name).joint_velocity
        v = out.duty * p.supply_voltage
        return gear * p.K_T * (v - p.K_T * w_r) / p.R_m

    def _truths(self) -> dict[str, ActuatorTruth]:
        """actuator_truth of every actuator, once per simulator state."""
        key = (self.counters.resets, self.sim.steps)
        if self._truth_key != key:
            self._truth_cache = {n: self.sim.actuator_truth(n) for n in self.boards}
            self._truth_key = key
        return self._truth_cache

    def step(self) -> StepOutput:
        """Boards decide on the current measurements, physics advances one dt, sensors read."""
        sim = self.sim
        truths = self._truths()
        outs = {n: b.update(sim.t, truths[n]) for n, b in self.boards.items()}
        if self.hyposea:
            sim.step({n: o.duty for n, o in outs.items()})
        else:
            sim.step({n: self._ideal_torque(n, o) for n, o in outs.items()})
        self.counters.steps += 1
        result = StepOutput(t=sim.t, board=outs)
        if self.sensors.status_due():
            result.status_due = True
            truths = self._truths()
            for name in self.boards:
                reading = self.sensors.status(name, truths[name])
                if reading is not None:
                    result.status[name] = reading
        result.vicon = self.sensors.vicon()
        if sim.event_count > self._event_index:
            result.events = list(sim.events[self._event_index :])
            self._event_index = sim.event_count
        return result

    def steps_due(self, elapsed_wall: float, steps_done: int, factor: float, batch: int) -> int:
        """Steps to run now to keep sim time at `factor` x the wall time since the start.

        elapsed_wall [s] and steps_done count from the same start; factor <= 0 means as fast
        as possible (`batch` steps per call).
        """
        if factor <= 0.0:
            return batch
        target = int(elapsed_wall * factor / self.sim.config.dt)
        return max(0, min(batch, target - steps_done))
