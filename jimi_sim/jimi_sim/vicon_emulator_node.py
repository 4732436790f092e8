"""`vicon_emulator` node: a simulated robot on the Vicon Tracker UDP stream, on its own.

For testing vicon_bridge without boards: the simulation runs in real time from a named
initial state with the motors shorted (zero duty), so the robot falls / stands passively.
For the full protocol-level swap use board_emulator (vicon:=true), which streams the Vicon
frames of the same simulation the boards drive.
"""

from __future__ import annotations

import time
from typing import Any

from rclpy.node import Node

from jimi_common.executor import run_node
from jimi_common.params import declare
from jimi_description.params import load_robot
from jimi_sim.emulation import SharedRobot, ViconStreamer
from jimi_sim.settings import PARAMETERS, sim_config

VICON_PARAMETERS = {
    'vicon_host': ('127.0.0.1', 'Vicon stream destination host', None, True),
    'vicon_port': (51001, 'Vicon stream destination UDP port', (1, 65535), True),
}


class ViconEmulatorNode(Node):
    """Advances a passive simulation in real time and streams its Vicon frames."""

    def __init__(self, **kwargs: Any) -> None:
        """Declare parameters, build the simulation and the streamer."""
        super().__init__('vicon_emulator', **kwargs)
        p = declare(self, {**PARAMETERS, **VICON_PARAMETERS})
        self.shared = SharedRobot(load_robot(p['robot']), sim_config(p), p['initial_state'])
        self.streamer = ViconStreamer(
            (p['vicon_host'], int(p['vicon_port'])), self.shared.sensors.backboard_markers
        )
        self.last = time.monotonic()
        self.create_timer(0.002, self._on_tick)

    def _on_tick(self) -> None:
        now = time.monotonic()
        dt, self.last = min(now - self.last, 0.05), now
        self.shared.advance('hip', dt, 0.0)
        self.streamer.send(self.shared.take_vicon())

    def destroy_node(self) -> None:
        """Close the socket."""
        self.streamer.close()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Run the Vicon emulator (Jazzy main shape)."""
    return run_node(ViconEmulatorNode, args)
