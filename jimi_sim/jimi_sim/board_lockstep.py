"""The board emulator in lockstep: the boards' clock is sim time, stepped when the graph answers.

The boards have no threads. After each status period the emulator waits, like the lockstep
simulator (jimi_sim/lockstep.py), until the graph has answered it: each board has received
the driver's COMMAND naming the STATUS its torque controller answered (the driver's
command_push), and the controller's joint_torque_command and the estimator's robot_state are
recent. Then it steps: /clock, the physics and every board's STATUS, the Vicon frames.
Commands drive the period after their arrival, so the protocol-level swap closes its loop on
any machine at what the graph allows (at most real_time_factor).
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
import time
from typing import Any

from rclpy.clock import Clock
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from std_srvs.srv import SetBool

from jimi_common import qos, topics
from jimi_hardware.board_emulator_core import EmulatedBoard
from jimi_msgs.msg import ActuatorCommand  # type: ignore[attr-defined]
from jimi_sim import conversions as cv
from jimi_sim.emulation import SharedRobot
from jimi_sim.lockstep import gate_from_parameters
from jimi_sim.lockstep_topics import follow_the_graph, gate_ready

STATUS_PERIOD = 1e-3  # [s] lockstep step: the boards' STATUS period (boards file: 1000 Hz)
ANSWER_WAIT = 0.005  # [s] wall: longest wait for the driver's UDP copy of a DDS answer
MAX_BATCH = 20  # steps per pump at most: never race to catch up a lockstep behind the wall


class BoardClock:
    """The boards' clock in lockstep: sim time [s], advanced by BoardLockstep."""

    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        """Sim time [s]."""
        return self.t


class BoardLockstep:
    """Steps the emulated boards of `node` in sim time when its graph has answered."""

    def __init__(
        self,
        node: Node,
        shared: SharedRobot,
        boards: dict[str, EmulatedBoard],
        clock: BoardClock,
        p: dict[str, Any],
        steady: Clock,
        on_step: Callable[[int], None],
    ) -> None:
        """p: the node's parameters; on_step(steps) runs after each step (Vicon, truth)."""
        self.node, self.shared, self.boards = node, shared, boards
        self.on_step = on_step
        self.paused = bool(p['start_paused'])
        self.clock = clock  # the boards' clock = sim time [s]
        self.gate = gate = gate_from_parameters(p)
        follow_the_graph(node, gate, self.pump)
        for name in boards:
            callback = partial(self._on_command, name)
            topic = topics.actuator_command(name)
            node.create_subscription(ActuatorCommand, topic, callback, qos.COMMAND)
        self.pub_clock = node.create_publisher(ClockMsg, topics.CLOCK, qos.RELIABLE)
        node.create_service(SetBool, '~/pause', self._on_pause)
        self.steps = 0
        self.faults_seen = 0
        self._restart_pacing()
        self.pub_clock.publish(cv.clock(0.0))
        node.create_timer(0.002, self.pump, clock=steady)  # discovery, sessions, timeouts

    def _restart_pacing(self) -> None:
        self.wall0, self.steps0 = time.monotonic(), self.steps

    def _on_command(self, name: str, msg: ActuatorCommand) -> None:
        """A torque controller answered status `msg.status_sequence` over DDS.

        The board has the answer only once the driver has pushed it over UDP (command_push:
        the COMMAND names the same status): wait for that COMMAND briefly, then the gate counts
        the board's answer, not the topic's (what drives the motor is what reached the board).
        """
        board = self.boards[name]
        wanted = int(msg.status_sequence)
        deadline = time.monotonic() + ANSWER_WAIT
        board.poll()
        while board.answered < wanted and board.wait_readable(deadline - time.monotonic()):
            board.poll()
        self.pump()

    def _on_pause(self, req: SetBool.Request, res: SetBool.Response) -> SetBool.Response:
        self.paused = self.shared.paused = bool(req.data)
        self._restart_pacing()
        res.success, res.message = True, 'paused' if req.data else 'running'
        return res

    def pump(self) -> None:
        """Serve the boards' sockets; take the steps the gate and the pace allow now."""
        for board in self.boards.values():
            board.poll()
        for name, board in self.boards.items():
            self.gate.on_command(name, board.answered)
        if self.paused or not all(b.session_open for b in self.boards.values()):
            self._restart_pacing()
            return
        factor = float(self.node.get_parameter('real_time_factor').value)
        for _ in range(MAX_BATCH):
            if factor > 0.0:
                due = (time.monotonic() - self.wall0) * factor / STATUS_PERIOD
                if self.steps - self.steps0 >= due:
                    return
            if not gate_ready(self.node, self.gate):
                self._restart_pacing()  # the pace counts from the graph's answer, not before
                return
            self._step()
        self._restart_pacing()

    def _step(self) -> None:
        """One status period: /clock, the physics and every board's STATUS, then on_step."""
        self.clock.t = (self.steps + 1) * STATUS_PERIOD
        self.pub_clock.publish(cv.clock(self.clock.t))
        sequences = {}
        for name, board in self.boards.items():
            sequence = board.emit_status(STATUS_PERIOD)
            if sequence is not None:
                sequences[name] = sequence
        self.steps += 1
        self.gate.published(time.monotonic(), self.clock.t, sequences)
        self.on_step(self.steps)
        if self.shared.faults > self.faults_seen:
            self.faults_seen = self.shared.faults
            self.paused = True
            self.node.get_logger().error(f'simulation fault, paused: {self.shared.last_fault}')
