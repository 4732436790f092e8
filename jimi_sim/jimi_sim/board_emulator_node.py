"""`board_emulator` node: the simulated HypoSEAs behind the driver's UDP board protocol.

One EmulatedBoard (jimi_hardware.board_emulator_core, the protocol codec of docs/protocol.md)
per actuator at the address/port of the boards file (default jimi_driver's boards_sim.yaml),
all driven by one simulation (jimi_sim.emulation.SharedRobot), so the unchanged
motor_board_driver runs against it. With vicon:=true the same simulation also streams the
Vicon Tracker UDP frames the vicon_bridge reads. Publishes ~/ground_truth/robot_state,
~/ground_truth/contact_events (every simulator event) on the boards' clock, and diagnostics. With
calibration_file set it first writes the encoder calibration the driver's routine would find
on these boards (the driver reads it once its sessions are open).

Two ways to keep time:
- free-running (lockstep:=false): each board runs its own thread on the wall clock, in real
  time, as hardware does; stamps are wall-clock, there is no /clock.
- lockstep:=true: the board clock is sim time, published on /clock, and the boards step when
  the graph has answered (jimi_sim/board_lockstep.py). It starts paused with
  start_paused:=true (~/pause un-pauses it) and runs only once every board has a session.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from std_srvs.srv import SetBool

from jimi_common import qos, topics
from jimi_common.executor import run_node
from jimi_common.params import declare
from jimi_description.params import load_robot
from jimi_hardware.board_config import default_path, load_boards, save_calibrations
from jimi_hardware.board_emulator_core import BoardFleet, EmulatedBoard, FaultConfig
from jimi_hardware.codec import load_codec
from jimi_msgs.msg import ContactEvent, RobotState  # type: ignore[attr-defined]
from jimi_sim import conversions as cv
from jimi_sim.board_lockstep import STATUS_PERIOD, BoardClock, BoardLockstep
from jimi_sim.emulation import RobotBoardPhysics, SharedRobot, ViconStreamer
from jimi_sim.settings import EMULATOR_PARAMETERS, PARAMETERS, sim_config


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
        sim_time = BoardClock()
        # lockstep: the boards' clock is sim time; free-running: the wall clock (monotonic)
        clock: Callable[[], float] = sim_time if self.lockstep else time.monotonic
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
                received_log=0,  # nothing here reads it
            )
            for k, (name, b) in enumerate(boards.items())
        }
        self.fleet = BoardFleet(list(self.boards.values()))
        self.vicon = (
            ViconStreamer(
                (p['vicon_host'], int(p['vicon_port'])), self.shared.sensors.backboard_markers
            )
            if p['vicon']
            else None
        )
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
        self.stepper: BoardLockstep | None = None
        if self.lockstep:
            self.stepper = BoardLockstep(
                self, self.shared, self.boards, sim_time, p, steady, self._after_step
            )
            self.truth_every = max(1, round(1.0 / (p['truth_rate'] * STATUS_PERIOD)))
        else:
            # free-running: start_paused freezes the robot until ~/pause false (arm_robot)
            self.paused = self.shared.paused = bool(p['start_paused'])
            self.create_service(SetBool, '~/pause', self._on_pause)
            self._frozen_vicon_due = 0.0  # wall time of the next frame while paused [s]
            self._factor_from = (time.monotonic(), self.shared.sim.t)  # (wall, sim) [s]
            self.create_timer(0.002, self._on_vicon)
            self.create_timer(1.0 / p['truth_rate'], self._on_truth)

    def _on_pause(self, req: SetBool.Request, res: SetBool.Response) -> SetBool.Response:
        """Free-running: freeze or release the robot (lockstep: BoardLockstep's ~/pause)."""
        self.paused = self.shared.paused = bool(req.data)
        res.success, res.message = True, 'paused' if req.data else 'running'
        return res

    def _after_step(self, steps: int) -> None:
        """Lockstep: the Vicon frames and the ground truth of the step just taken."""
        self._on_vicon()
        if steps % self.truth_every == 0:
            self._on_truth()

    # -- ground truth, Vicon, diagnostics (both modes) ----------------------------------------

    def _on_vicon(self) -> None:
        readings = self.shared.take_vicon()
        now = time.monotonic()
        if not self.lockstep and self.paused and now >= self._frozen_vicon_due:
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
        # lockstep: stamped with sim time, the graph's clock; free-running: with the wall
        # clock, the sim time t being now (an event at sim time e.t happened t - e.t ago)
        now = None if self.lockstep else self.get_clock().now().nanoseconds
        for event in events:  # touch-down, lift-off, slip, cone, fall: every one
            msg = cv.contact_event(event)
            if now is not None:
                msg.header.stamp = cv.to_time(now * 1e-9 - (t - event.t))
            self.pub_events.publish(msg)
        truth = cv.robot_state(state, t)
        if now is not None:
            truth.header.stamp = cv.to_time(now * 1e-9)
        self.pub_truth.publish(truth)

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
        if self.stepper is not None:
            values |= {'paused': self.stepper.paused, **self.stepper.gate.diagnostic_values()}
        else:
            values['paused'] = self.paused
            wall, sim_t = time.monotonic(), s.sim.t
            if not self.paused and wall > self._factor_from[0]:  # sim s per wall s, last period
                factor = (sim_t - self._factor_from[1]) / (wall - self._factor_from[0])
                values['real_time_factor_achieved'] = f'{factor:.3f}'
            self._factor_from = (wall, sim_t)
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
