"""hyposea_torque_controller: joint torque -> motor voltage/duty per actuator (4.25-4.29).

Subscribes joint_torque_command, actuators/<name>/state and (optionally)
actuators/<name>/estimate; publishes actuators/<name>/command at every actuator state.
"""

from __future__ import annotations

from collections.abc import Callable

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.node import Node

from jimi_common import intra_process as ipc
from jimi_common import qos, topics
from jimi_common.clock import now_seconds
from jimi_common.executor import run_node
from jimi_control.conversions import (
    actuator_measurement,
    fill_actuator_command,
    stamp_to_seconds,
    torque_command_to_dict,
)
from jimi_control.errors import ControlError
from jimi_control.hyposea_torque import HypoSeaTorqueController
from jimi_control.node_params import declare_torque_parameters
from jimi_control.ros_helpers import diagnostics
from jimi_description.params import actuator_summary, load_robot
from jimi_msgs.msg import (  # type: ignore[attr-defined]
    ActuatorCommand,
    ActuatorState,
    HypoSeaEstimate,
    JointTorqueCommand,
)


class HypoSeaTorqueControllerNode(Node):
    """One torque loop per actuator, run at the actuator state rate."""

    def __init__(self, **kwargs):
        super().__init__('hyposea_torque_controller', **kwargs)
        settings = declare_torque_parameters(self)
        robot = load_robot(settings.robot, settings.params_file)
        names, gains = settings.actuators, settings.gains
        self.actuator_params = {n: actuator_summary(robot.actuators[n]) for n in names}
        self.loops = {n: HypoSeaTorqueController(robot.actuators[n], gains) for n in names}
        self.desired: dict[str, tuple[float, float]] = {}  # name -> (torque, stamp)
        self.estimates: dict[str, HypoSeaEstimate] = {}
        self.rejected = 0
        self.disabled_reason: dict[str, str] = {}
        # One message per actuator, refilled: in-process subscribers read it in their callback
        self._commands = {n: ActuatorCommand() for n in names}
        self.pubs = {
            n: ipc.create_publisher(self, ActuatorCommand, topics.actuator_command(n), qos.COMMAND)
            for n in names
        }
        sensor = qos.SENSOR
        ipc.create_subscription(
            self, JointTorqueCommand, topics.JOINT_TORQUE_COMMAND, self._on_torque, sensor
        )
        for n in names:
            ipc.create_subscription(
                self, ActuatorState, topics.actuator_state(n), self._state_cb(n), sensor
            )
            ipc.create_subscription(
                self,
                HypoSeaEstimate,
                topics.actuator_estimate(n),
                self._estimate_cb(n),
                qos.SENSOR,
            )
        reliable = qos.RELIABLE
        self.diag_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, reliable)
        ipc.create_timer(self, 1.0, self._diagnostics)

    def _state_cb(self, name: str) -> Callable[[ActuatorState], None]:
        return lambda msg: self._on_state(name, msg)

    def _estimate_cb(self, name: str) -> Callable[[HypoSeaEstimate], None]:
        def store(msg: HypoSeaEstimate) -> None:
            self.estimates[name] = msg

        return store

    def _on_torque(self, msg: JointTorqueCommand) -> None:
        try:
            torques = torque_command_to_dict(msg)
        except ControlError as exc:
            self.rejected += 1
            self.get_logger().warn(
                f'joint_torque_command rejected: {exc}', throttle_duration_sec=1.0
            )
            return
        stamp = stamp_to_seconds(msg.header.stamp)
        for n, tau in torques.items():
            if n in self.loops:
                self.desired[n] = (tau, stamp)

    def _on_state(self, name: str, msg: ActuatorState) -> None:
        loop = self.loops[name]
        t = now_seconds(self)
        meas = actuator_measurement(msg, self.estimates.get(name), loop.p.G_je, loop.p.G_er)
        if name not in self.desired:
            cmd = loop.disabled('no joint_torque_command yet')
        else:
            tau, stamp = self.desired[name]
            cmd = loop.step(t, tau, meas, tau_stamp=stamp)
        self.disabled_reason[name] = cmd.reason
        out = fill_actuator_command(
            self._commands[name], t, name, cmd, loop.current_limit, loop.gains.max_duty
        )
        out.status_sequence = msg.sequence  # the state this answers (bench/closed_loop.py)
        self.pubs[name].publish(out)

    def _diagnostics(self) -> None:
        entries = []
        for n, loop in self.loops.items():
            reason = self.disabled_reason.get(n, 'no actuator state yet')
            values = {
                'rejected_measurements': loop.rejected,
                'limited_commands': loop.limited,
                'states_handled_too_rarely': loop.too_slow,
                'rejected_torque_commands': self.rejected,
                'disabled_reason': reason,
                'actuator_params': self.actuator_params[n],
            }
            level = DiagnosticStatus.WARN if reason else DiagnosticStatus.OK
            entries.append((level, n, reason or 'running', n, values))
        self.diag_pub.publish(diagnostics(self, entries))


def main(args: list[str] | None = None) -> int:
    """Run the node (Jazzy shape)."""
    return run_node(HypoSeaTorqueControllerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
