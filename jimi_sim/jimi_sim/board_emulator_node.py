"""`board_emulator` node: the simulated HypoSEAs behind the driver's UDP board protocol.

One EmulatedBoard (jimi_driver.board_emulator_core, the protocol codec of docs/protocol.md)
per actuator at the address/port of the boards file (default jimi_driver's boards_sim.yaml),
all driven by one real-time simulation (jimi_sim.emulation.SharedRobot), so the unchanged
motor_board_driver runs against it. With vicon:=true the same simulation also streams the
Vicon Tracker UDP frames the vicon_bridge reads. Publishes ~/ground_truth/robot_state and
diagnostics (wall-clock stamps: the protocol-level swap runs in real time, no /clock).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import QoSProfile, QoSReliabilityPolicy

from jimi_description.executor import spin
from jimi_description.params import load_robot
from jimi_driver.board_config import default_path, load_boards
from jimi_driver.board_emulator_core import BoardFleet, EmulatedBoard, FaultConfig
from jimi_msgs.msg import RobotState  # type: ignore[attr-defined]
from jimi_sim import conversions as cv
from jimi_sim.emulation import RobotBoardPhysics, SharedRobot, ViconStreamer
from jimi_sim.node_params import declare
from jimi_sim.settings import PARAMETERS, Spec, sim_config

EMULATOR_PARAMETERS: dict[str, Spec] = {
    'boards_file': (
        'boards_sim.yaml',
        'jimi_driver boards YAML (name in its config or path)',
        None,
        True,
    ),
    'bind_address': ('127.0.0.1', 'address the emulated boards bind', None, True),
    'status_loss': (0.0, 'STATUS packet loss probability per board [-]', (0.0, 1.0), True),
    'vicon': (True, 'also stream Vicon Tracker UDP frames of the same simulation', None, True),
    'vicon_host': ('127.0.0.1', 'Vicon stream destination host', None, True),
    'vicon_port': (51001, 'Vicon stream destination UDP port', (1, 65535), True),
    'truth_rate': (100.0, 'ground truth robot_state rate [Hz]', (0.1, 1000.0), True),
}


class BoardEmulatorNode(Node):
    """Runs the emulated boards (their own threads) and forwards Vicon frames."""

    def __init__(self, **kwargs: Any) -> None:
        """Declare parameters, start the boards and the Vicon streamer."""
        super().__init__('board_emulator', **kwargs)
        table = {k: v for k, v in PARAMETERS.items() if k not in ('status_loss',)}
        p = declare(self, {**table, **EMULATOR_PARAMETERS})
        p['status_loss'] = 0.0  # board-level loss is the board's FaultConfig below
        self.shared = SharedRobot(load_robot(p['robot']), sim_config(p), p['initial_state'])
        file = Path(p['boards_file'])
        boards = load_boards(file if file.exists() else default_path(p['boards_file']))
        self.fleet = BoardFleet(
            [
                EmulatedBoard(
                    b.board_id,
                    (p['bind_address'], b.port),
                    RobotBoardPhysics(self.shared, name, b.counts_per_rev),
                    FaultConfig(loss=float(p['status_loss']), seed=int(p['seed']) + k),
                    counts_per_rev=b.counts_per_rev,
                )
                for k, (name, b) in enumerate(boards.items())
            ]
        ).__enter__()
        self.vicon = ViconStreamer((p['vicon_host'], int(p['vicon_port']))) if p['vicon'] else None
        self.pub_truth = self.create_publisher(RobotState, '~/ground_truth/robot_state', 10)
        reliable = QoSProfile(depth=10, reliability=QoSReliabilityPolicy.RELIABLE)
        self.pub_diag = self.create_publisher(DiagnosticArray, 'diagnostics', reliable)
        self.create_timer(0.002, self._on_vicon)
        self.create_timer(1.0 / p['truth_rate'], self._on_truth)
        self.create_timer(1.0, self._on_diagnostics)

    def _on_vicon(self) -> None:
        readings = self.shared.take_vicon()
        if self.vicon is not None and readings:
            self.vicon.send(readings)

    def _on_truth(self) -> None:
        with self.shared.lock:
            state, t = self.shared.sim.robot_state(), self.shared.sim.t
        msg = cv.robot_state(state, t)
        msg.header.stamp = self.get_clock().now().to_msg()
        self.pub_truth.publish(msg)

    def _on_diagnostics(self) -> None:
        s = self.shared
        st = DiagnosticStatus(name='board_emulator', hardware_id='jimi_sim')
        st.level = DiagnosticStatus.ERROR if s.faults else DiagnosticStatus.OK
        st.message = s.last_fault or f'{len(self.fleet.boards)} boards, sim t {s.sim.t:.3f} s'
        values = {'sim_time': f'{s.sim.t:.3f}', 'faults': s.faults}
        for b in self.fleet.boards:
            values[f'board_{b.board_id}_status_sent'] = b.counters.status_sent
            values[f'board_{b.board_id}_sessions'] = b.counters.sessions_opened
        if self.vicon is not None:
            values['vicon_frames_sent'] = self.vicon.sent
            values['vicon_send_errors'] = self.vicon.errors
        st.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        msg = DiagnosticArray(status=[st])
        msg.header.stamp = self.get_clock().now().to_msg()
        self.pub_diag.publish(msg)

    def destroy_node(self) -> None:
        """Stop the boards' threads and close the Vicon socket."""
        self.fleet.__exit__(None, None, None)
        if self.vicon is not None:
            self.vicon.close()
        super().destroy_node()


def main(args: list[str] | None = None) -> None:
    """Run the board emulator (Jazzy main shape)."""
    rclpy.init(args=args)
    node = BoardEmulatorNode()
    try:
        spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
