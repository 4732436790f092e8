"""`board_emulator` node: the simulated HypoSEAs behind the driver's UDP board protocol.

One EmulatedBoard (jimi_hardware.board_emulator_core, the protocol codec of docs/protocol.md)
per actuator at the address/port of the boards file (default jimi_driver's boards_sim.yaml),
all driven by one simulation (jimi_sim.emulation.SharedRobot), so the unchanged
motor_board_driver runs against it. With vicon:=true the same simulation also streams the
Vicon Tracker UDP frames the vicon_bridge reads. Publishes ~/ground_truth/robot_state,
~/ground_truth/contact_events (every simulator event, sim time) and diagnostics. With
calibration_file set it first writes the encoder calibration the driver's routine would find
on these boards (the driver reads it once its sessions are open).

Two ways to keep time:
- free-running (lockstep:=false): each board runs its own thread on the wall clock, in real
  time, as hardware does; stamps are wall-clock, there is no /clock.
- lockstep:=true: the board clock is sim time, published on /clock. The boards have no
  threads: after each status period the node waits, like the lockstep simulator
  (jimi_sim/lockstep.py), until the graph has answered it (each board has received the
  driver's COMMAND naming the STATUS its torque controller answered, which needs the driver's
  command_push; the controller's joint_torque_command and the estimator's robot_state are
  recent), then steps. Commands drive the period after their arrival. So the
  protocol-level swap closes its loop on any machine, at what the graph allows (at most
  real_time_factor). It starts paused with start_paused:=true (~/pause un-pauses it) and runs
  only once every board has a session.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
from pathlib import Path
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from std_srvs.srv import SetBool

from jimi_common import qos, topics
from jimi_common.executor import run_node
from jimi_common.params import declare
from jimi_description.params import load_robot
from jimi_hardware.board_config import default_path, load_boards, save_calibrations
from jimi_hardware.board_emulator_core import BoardFleet, EmulatedBoard, FaultConfig
from jimi_hardware.codec import load_codec
from jimi_msgs.msg import (  # type: ignore[attr-defined]
    ActuatorCommand,
    ContactEvent,
    RobotState,
)
from jimi_sim import conversions as cv
from jimi_sim.emulation import RobotBoardPhysics, SharedRobot, ViconStreamer
from jimi_sim.lockstep import LockstepGate, gate_from_parameters
from jimi_sim.lockstep_topics import follow_the_graph
from jimi_sim.settings import PARAMETERS, Spec, sim_config

EMULATOR_PARAMETERS: dict[str, Spec] = {
    'boards_file': (
        'boards_sim.yaml',
        'jimi_driver boards YAML (name in its config or path)',
        None,
        True,
    ),
    'bind_address': ('127.0.0.1', 'address the emulated boards bind', None, True),
    'codec': ('jimi_v1', "the emulated boards' wire format (the driver's codec)", None, True),
    'status_loss': (0.0, 'STATUS packet loss probability per board [-]', (0.0, 1.0), True),
    'vicon': (True, 'also stream Vicon Tracker UDP frames of the same simulation', None, True),
    'vicon_host': ('127.0.0.1', 'Vicon stream destination host', None, True),
    'vicon_port': (51001, 'Vicon stream destination UDP port', (1, 65535), True),
    'truth_rate': (100.0, 'ground truth robot_state rate [Hz]', (0.1, 1000.0), True),
    'calibration_file': (
        '',
        "write the emulated encoders' calibration here before the boards start ('' = do not)",
        None,
        True,
    ),
}

STATUS_PERIOD = 1e-3  # [s] lockstep step: the boards' STATUS period (boards file: 1000 Hz)
ANSWER_WAIT = 0.005  # [s] wall: longest wait for the driver's UDP copy of a DDS answer


class BoardEmulatorNode(Node):
    """Runs the emulated boards (free-running threads, or stepped in lockstep) and Vicon."""

    def __init__(self, **kwargs: Any) -> None:
        """Declare parameters, write the calibration, start the boards and the Vicon streamer."""
        super().__init__('board_emulator', **kwargs)
        table = {k: v for k, v in PARAMETERS.items() if k not in ('status_loss',)}
        p = declare(self, {**table, **EMULATOR_PARAMETERS})
        self.p = p
        self.shared = SharedRobot(load_robot(p['robot']), sim_config(p), p['initial_state'])
        file = Path(p['boards_file'])
        boards = load_boards(file if file.exists() else default_path(p['boards_file']))
        if p['calibration_file']:  # before any board answers: the driver reads it after that
            written = save_calibrations(p['calibration_file'], self.shared.calibrations(boards))
            self.get_logger().info(f'emulated encoder calibration written to {written}')
        self.lockstep = bool(p['lockstep'])
        self.board_clock = 0.0  # lockstep: the boards' clock = sim time [s]
        # lockstep: the boards' clock is sim time; free-running: the wall clock (monotonic)
        clock: Callable[[], float] = self._board_time if self.lockstep else time.monotonic
        codec = load_codec(p['codec'])
        self.boards = {
            name: EmulatedBoard(
                b.board_id,
                (p['bind_address'], b.port),
                RobotBoardPhysics(
                    self.shared, name, b.counts_per_rev, b.rotor_direction, b.hypo_direction
                ),
                FaultConfig(loss=float(p['status_loss']), seed=int(p['seed']) + k),
                counts_per_rev=b.counts_per_rev,
                clock=clock,
                codec=codec,
            )
            for k, (name, b) in enumerate(boards.items())
        }
        self.fleet = BoardFleet(list(self.boards.values()))
        self.vicon = ViconStreamer((p['vicon_host'], int(p['vicon_port']))) if p['vicon'] else None
        if self.vicon is not None and not self.lockstep:
            self.shared.on_vicon = self.vicon.send  # from the boards' physics threads
        if not self.lockstep:
            self.fleet.__enter__()  # each board on its own wall-clock thread
        self.pub_truth = self.create_publisher(RobotState, topics.TRUTH_STATE, 10)
        self.pub_events = self.create_publisher(ContactEvent, topics.TRUTH_EVENTS, qos.RELIABLE)
        self._event_index = 0  # simulator events already published
        self.pub_diag = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, qos.RELIABLE)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(1.0, self._on_diagnostics, clock=steady)
        self.gate: LockstepGate | None = None
        if self.lockstep:
            self._start_lockstep(p, steady)
        else:
            # free-running: start_paused freezes the robot until ~/pause false (arm_robot)
            self.paused = self.shared.paused = bool(p['start_paused'])
            self.create_service(SetBool, '~/pause', self._on_pause)
            self._frozen_vicon_due = 0.0  # wall time of the next frame while paused [s]
            self.create_timer(0.002, self._on_vicon)
            self.create_timer(1.0 / p['truth_rate'], self._on_truth)

    # -- lockstep ----------------------------------------------------------------------------

    def _start_lockstep(self, p: dict[str, Any], steady: Clock) -> None:
        self.paused = bool(p['start_paused'])
        self.gate = gate = gate_from_parameters(p)
        follow_the_graph(self, gate, self._pump)
        for name in self.boards:
            callback = partial(self._on_command, name)
            topic = topics.actuator_command(name)
            self.create_subscription(ActuatorCommand, topic, callback, qos.COMMAND)
        self.pub_clock = self.create_publisher(ClockMsg, topics.CLOCK, qos.RELIABLE)
        self.create_service(SetBool, '~/pause', self._on_pause)
        self.truth_every = max(1, round(1.0 / (p['truth_rate'] * STATUS_PERIOD)))
        self.steps = 0
        self.faults_seen = 0
        self._restart_pacing()
        self.pub_clock.publish(cv.clock(0.0))
        self.create_timer(0.002, self._pump, clock=steady)  # discovery, sessions, timeouts

    def _board_time(self) -> float:
        return self.board_clock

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
        self._pump()

    def _on_pause(self, req: SetBool.Request, res: SetBool.Response) -> SetBool.Response:
        self.paused = self.shared.paused = bool(req.data)
        if self.lockstep:
            self._restart_pacing()
        res.success, res.message = True, 'paused' if req.data else 'running'
        return res

    def _pump(self) -> None:
        """Serve the boards' sockets; take the steps the gate and the pace allow now."""
        for board in self.boards.values():
            board.poll()
        assert self.gate is not None
        for name, board in self.boards.items():
            self.gate.on_command(name, board.answered)
        if self.paused or not all(b.session_open for b in self.boards.values()):
            self._restart_pacing()
            return
        factor = float(self.get_parameter('real_time_factor').value)
        for _ in range(20):  # never race to catch up a lockstep behind the wall clock
            if factor > 0.0:
                due = (time.monotonic() - self.wall0) * factor / STATUS_PERIOD
                if self.steps - self.steps0 >= due:
                    return
            assert self.gate is not None
            dropouts = self.gate.counters.dropouts
            if not self.gate.ready(time.monotonic()):
                self._restart_pacing()  # the pace counts from the graph's answer, not before
                return
            if self.gate.counters.dropouts > dropouts:
                self.get_logger().warning(
                    f'lockstep: no answer within lockstep_timeout from '
                    f'{", ".join(self.gate.last_dropped)}: not waited for until heard again'
                )
            self._step()
        self._restart_pacing()

    def _step(self) -> None:
        """One status period: /clock, the physics and every board's STATUS, the Vicon frames."""
        assert self.gate is not None
        self.board_clock = (self.steps + 1) * STATUS_PERIOD
        self.pub_clock.publish(cv.clock(self.board_clock))
        sequences = {}
        for name, board in self.boards.items():
            sequence = board.emit_status(STATUS_PERIOD)
            if sequence is not None:
                sequences[name] = sequence
        self.steps += 1
        self.gate.published(time.monotonic(), self.board_clock, sequences)
        self._on_vicon()
        if self.steps % self.truth_every == 0:
            self._on_truth()
        if self.shared.faults > self.faults_seen:
            self.faults_seen = self.shared.faults
            self.paused = True
            self.get_logger().error(f'simulation fault, paused: {self.shared.last_fault}')

    # -- both modes --------------------------------------------------------------------------

    def _on_vicon(self) -> None:
        readings = self.shared.take_vicon()
        now = time.monotonic()
        if self.paused and not self.lockstep and now >= self._frozen_vicon_due:
            # Frozen until armed, the robot is still seen at the Vicon rate: the estimator
            # settles on it, and arming does not start a 500 Hz pose stream at the worst time.
            self._frozen_vicon_due = now + 1.0 / self.shared.sensors.config.vicon_rate
            readings += self.shared.frozen_vicon()
        if self.vicon is not None and readings:
            self.vicon.send(readings)

    def _on_truth(self) -> None:
        with self.shared.lock:
            sim = self.shared.sim
            state, t = sim.robot_state(), sim.t
            events = sim.events[self._event_index :]
            self._event_index = sim.event_count
        for event in events:  # touch-down, lift-off, slip, cone, fall: every one, sim time
            self.pub_events.publish(cv.contact_event(event))
        msg = cv.robot_state(state, t)
        if not self.lockstep:  # lockstep: the sim time cv.robot_state stamped
            msg.header.stamp = self.get_clock().now().to_msg()
        self.pub_truth.publish(msg)

    def _on_diagnostics(self) -> None:
        s = self.shared
        st = DiagnosticStatus(name='board_emulator', hardware_id='jimi_sim')
        st.level = DiagnosticStatus.ERROR if s.faults else DiagnosticStatus.OK
        st.message = s.last_fault or f'{len(self.boards)} boards, sim t {s.sim.t:.3f} s'
        values: dict[str, object] = {
            'sim_time': f'{s.sim.t:.3f}',
            'faults': s.faults,
            'fallen': s.sim.fallen,
        }
        for b in self.boards.values():
            values[f'board_{b.board_id}_status_sent'] = b.counters.status_sent
            values[f'board_{b.board_id}_sessions'] = b.counters.sessions_opened
        if self.vicon is not None:
            values['vicon_frames_sent'] = self.vicon.sent
            values['vicon_send_errors'] = self.vicon.errors
        if self.gate is not None:
            c = self.gate.counters
            values |= {
                'paused': self.paused,
                'lockstep_steps': c.steps,
                'lockstep_timeouts': c.timeouts,
                'lockstep_wait_mean_s': f'{c.wait_total / max(c.steps, 1):.6f}',
                'lockstep_wait_max_s': f'{c.wait_max:.6f}',
                'lockstep_waiting_for': ','.join(self.gate.waiting_for()),
                'lockstep_dropouts': c.dropouts,
                'lockstep_not_followed': ','.join(self.gate.dropped()),
            }
        st.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        msg = DiagnosticArray(status=[st])
        msg.header.stamp = self.get_clock().now().to_msg()
        self.pub_diag.publish(msg)

    def destroy_node(self) -> None:
        """Stop the boards (their threads, or only their sockets) and the Vicon socket."""
        self.fleet.__exit__(None, None, None)
        if self.vicon is not None:
            self.vicon.close()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Run the board emulator (Jazzy main shape)."""
    return run_node(BoardEmulatorNode, args)
