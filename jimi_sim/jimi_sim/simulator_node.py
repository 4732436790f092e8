"""`simulator` node: the topic-level swap for motor_board_driver + vicon_bridge, plus truth.

Publishes /clock, actuators/<name>/state, joint_states, vicon/<body>/pose (the driver's and
bridge's topics and types), ~/ground_truth/{robot_state,energy,contact_events}, diagnostics,
and with ground_truth_state:=true also robot_state. Subscribes actuators/<name>/command and
estop. Services ~/reset, ~/pause, ~/step, ~/push, ~/arm, and the driver's
motor_board_driver/arm and motor_board_driver/calibrate (a no-op: simulated encoders are
exact). Stamps are sim time. With lockstep:=true it also follows joint_torque_command and
steps only once the graph has answered the previous step (jimi_sim/lockstep.py).
"""

from __future__ import annotations

from functools import partial
import time
from typing import Any

from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from std_msgs.msg import Bool
from std_srvs.srv import SetBool

from jimi_common import qos, topics
from jimi_common.executor import run_node
from jimi_common.params import declare
from jimi_description.params import ACTUATOR_NAMES, load_robot
from jimi_msgs.msg import (  # type: ignore[attr-defined]
    ActuatorCommand,
)
from jimi_msgs.srv import Calibrate, Push, Reset, Step  # type: ignore[attr-defined]
from jimi_sim import conversions as cv
from jimi_sim.errors import SimError
from jimi_sim.lockstep import LockstepGate, gate_from_parameters
from jimi_sim.lockstep_topics import follow_the_graph, gate_ready
from jimi_sim.runner import SimRunner, StepOutput
from jimi_sim.settings import PARAMETERS, sim_config
from jimi_sim.step_topics import step_publishers


class SimulatorNode(Node):
    """Steps a SimRunner on a steady wall timer (real time x factor, or as fast as possible)."""

    def __init__(self, **kwargs: Any) -> None:
        """Declare parameters, build the runner, wire topics, services and timers."""
        super().__init__('simulator', **kwargs)
        p = declare(self, PARAMETERS)
        clamp = p['limit_policy'] == 'clamp'
        robot, config = load_robot(p['robot']), sim_config(p)
        self.runner = SimRunner(
            robot, config, p['initial_state'], p['command_timeout'], clamp, p['armed']
        )
        self.runner.paused = bool(p['start_paused'])
        self.topics = step_publishers(self, bool(p['ground_truth_state']))
        for n in ACTUATOR_NAMES:
            callback = partial(self._on_command, n)
            self.create_subscription(
                ActuatorCommand, topics.actuator_command(n), callback, qos.COMMAND
            )
        self.create_subscription(Bool, topics.ESTOP, self._on_estop, qos.LATCHED)
        self.gate: LockstepGate | None = None
        if p['lockstep']:
            # the simulator's own ground-truth robot_state needs no waiting for
            self.gate = gate_from_parameters(p, bool(p['ground_truth_state']))
            follow_the_graph(self, self.gate, self._pump)
        self.create_service(Reset, '~/reset', self._on_reset)
        self.create_service(SetBool, '~/pause', self._on_pause)
        self.create_service(Step, '~/step', self._on_step)
        self.create_service(Push, '~/push', self._on_push)
        self.create_service(SetBool, '~/arm', self._on_arm)
        # the driver's own service names too, so its clients work unchanged in the topic swap
        self.create_service(SetBool, 'motor_board_driver/arm', self._on_arm)
        self.create_service(Calibrate, 'motor_board_driver/calibrate', self._on_calibrate)
        dt = self.runner.sim.config.dt
        self.truth_every = max(1, round(1.0 / (p['ground_truth_rate'] * dt)))
        self.energy_every = max(1, round(1.0 / (p['energy_rate'] * dt)))
        self.faults, self.last_fault = 0, ''
        self._diag_wall, self._diag_sim = time.monotonic(), 0.0  # achieved RTF on diagnostics
        self._restart_pacing()
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        group = MutuallyExclusiveCallbackGroup()
        self.create_timer(min(dt, 0.002), self._on_tick, callback_group=group, clock=steady)
        self.create_timer(1.0, self._on_diagnostics, clock=steady)

    def _restart_pacing(self) -> None:
        self.wall0, self.steps0 = time.monotonic(), 0

    def _on_command(self, name: str, msg: ActuatorCommand) -> None:
        if msg.name and msg.name != name:
            self.runner.counters.rejected_commands += 1
            self.runner.counters.last_rejection = f'command on the {name} topic names {msg.name!r}'
            return
        self.runner.command(name, cv.command_request(msg, self.runner.sim.t))
        if self.gate is not None:
            self.gate.on_command(name, int(msg.status_sequence))
            self._pump()

    def _on_estop(self, msg: Bool) -> None:
        self.runner.set_estop(bool(msg.data))

    def _on_tick(self) -> None:
        self._pump()

    def _pump(self) -> None:
        """Take the steps the pace (and in lockstep the gate) allows now."""
        if self.runner.paused:
            return
        factor = float(self.get_parameter('real_time_factor').value)
        batch = 20
        n = self.runner.steps_due(time.monotonic() - self.wall0, self.steps0, factor, batch)
        if self.gate is not None and n >= batch:
            self._restart_pacing()  # lockstep behind the wall clock: never race to catch up
        self.steps0 += self.advance(n, gated=self.gate is not None)

    def advance(self, n: int, gated: bool = False) -> int:
        """Run up to n steps and publish them; a SimError pauses (reported). Steps done.

        gated: stop early when the lockstep gate is still waiting for the graph's answer.
        """
        for k in range(n):
            if gated and self.gate is not None and not gate_ready(self, self.gate):
                return k
            try:
                out = self.runner.step()
            except SimError as exc:
                self.faults += 1
                self.last_fault = str(exc)
                self.get_logger().error(f'simulation fault, paused: {exc}')
                self.runner.paused = True
                return k
            self._publish(out)
        return n

    def _publish(self, out: StepOutput) -> None:
        r = self.runner
        truth = r.counters.steps % self.truth_every == 0
        energy = r.counters.steps % self.energy_every == 0
        for key, msg in cv.step_messages(out, r, truth, energy):
            for publisher in self.topics.get(key, ()):
                publisher.publish(msg)
        if self.gate is not None:
            sequences = {n: s.sequence % (1 << 32) for n, s in out.status.items()}
            self.gate.published(time.monotonic(), out.t, sequences)

    def _on_reset(self, req: Reset.Request, res: Reset.Response) -> Reset.Response:
        res.success, res.message = self.runner.try_reset(req.initial_state)
        if res.success:
            self._restart_pacing()
            if self.gate is not None:
                self.gate.reset()
            self.topics['clock'][0].publish(cv.clock(0.0))
        return res

    def _on_pause(self, req: SetBool.Request, res: SetBool.Response) -> SetBool.Response:
        self.runner.paused = bool(req.data)
        self._restart_pacing()
        res.success, res.message = True, 'paused' if req.data else 'running'
        return res

    def _on_step(self, req: Step.Request, res: Step.Response) -> Step.Response:
        done = self.advance(int(req.steps)) if self.runner.paused else -1
        res.success = done == req.steps
        res.message = f'{done} of {req.steps} steps' if done >= 0 else 'refused: not paused'
        res.sim_time = self.runner.sim.t
        return res

    def _on_push(self, req: Push.Request, res: Push.Response) -> Push.Response:
        args = (req.force_x, req.force_z, req.duration, req.start_delay)
        res.success, res.message = self.runner.try_push(*args)
        return res

    def _on_arm(self, req: SetBool.Request, res: SetBool.Response) -> SetBool.Response:
        res.success, res.message = self.runner.arm(bool(req.data))
        return res

    def _on_calibrate(self, req: Calibrate.Request, res: Calibrate.Response) -> Calibrate.Response:
        res.success, res.message, offsets = self.runner.calibrate(list(req.actuators))
        res.spring_zero_offsets = res.joint_offsets = offsets
        return res

    def _on_diagnostics(self) -> None:
        now, t = time.monotonic(), self.runner.sim.t
        wall, sim = now - self._diag_wall, t - self._diag_sim
        self._diag_wall, self._diag_sim = now, t
        achieved = sim / wall if wall > 0.0 else 0.0  # negative after a reset: shown as 0
        extra = {'real_time_factor_achieved': f'{max(achieved, 0.0):.2f}'}
        if self.gate is not None:
            extra |= self.gate.diagnostic_values()
        msg = cv.diagnostics(self.runner, self.faults, self.last_fault, extra)
        self.topics['diagnostics'][0].publish(msg)


def main(args: list[str] | None = None) -> int:
    """Run the simulator node (Jazzy main shape)."""
    return run_node(SimulatorNode, args)
