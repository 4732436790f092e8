"""centroidal_controller: the chapter-5 hopping controller as a ROS 2 node (thin wrapper).

Subscribes robot_state, cmd_vel, apex_height, estop; publishes joint_torque_command and
controller/status; service ~/arm (std_srvs/SetBool). The 1 kHz step runs in its own callback
group; a step whose wall time exceeds the period is counted as an overrun. No
joint_torque_command is published before the first robot_state arrives (the torque controllers
keep their outputs disabled meanwhile): a command computed from no state answers nothing, and
a lockstep simulation (jimi_sim/lockstep.py) must not take it for the controller's answer and
let the robot fall while this node's subscription is still being discovered.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Twist
from rcl_interfaces.msg import SetParametersResult
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import Bool, Float64
from std_srvs.srv import SetBool

from jimi_common import intra_process as ipc
from jimi_common import qos, topics
from jimi_common.clock import now_seconds
from jimi_common.executor import run_node
from jimi_control import warm_up
from jimi_control.controller import CentroidalController, EstimatedState
from jimi_control.conversions import (
    controller_diagnostics,
    fill_status,
    fill_torque_command,
    robot_state_to_estimate,
)
from jimi_control.errors import ControlError
from jimi_control.gains import PARAMETERS, ControlGains
from jimi_control.node_params import declare_controller_parameters
from jimi_control.ros_helpers import diagnostics
from jimi_description.params import actuator_summary, link_summary, load_robot
from jimi_msgs.msg import (  # type: ignore[attr-defined]
    ControllerStatus,
    JointTorqueCommand,
    RobotState,
)


class CentroidalControllerNode(Node):
    """Wires the CentroidalController core to topics, parameters and a 1 kHz timer."""

    def __init__(self, **kwargs):
        super().__init__('centroidal_controller', **kwargs)
        settings = declare_controller_parameters(self)
        values, backend, robot_name = settings.values, settings.backend, settings.robot
        self.trigger, self.status_every = settings.trigger, settings.status_every
        self.robot = load_robot(robot_name, settings.params_file)
        self.actuator_params = {
            'link_params': link_summary(self.robot),
            **{
                f'actuator_params {n}': actuator_summary(a)
                for n, a in self.robot.actuators.items()
            },
        }
        gains = ControlGains.from_dict(values)
        warm_up.controller(self.robot, gains, str(backend))
        self.core = CentroidalController(self.robot, gains, backend=str(backend))
        self.state: EstimatedState | None = None
        self.rejected_states = 0
        self.rejected_commands = 0  # cmd_vel / apex_height refused
        self.step_count = 0
        self.step_times: deque[float] = deque(maxlen=10000)  # wall time per step [s]
        self.add_on_set_parameters_callback(self._on_parameters)
        self.torque_pub = ipc.create_publisher(
            self, JointTorqueCommand, topics.JOINT_TORQUE_COMMAND, qos.SENSOR
        )
        self.status_pub = ipc.create_publisher(
            self, ControllerStatus, topics.CONTROLLER_STATUS, qos.RELIABLE
        )
        self.diag_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, qos.RELIABLE)
        sensor = qos.SENSOR
        ipc.create_subscription(
            self, RobotState, topics.ROBOT_STATE, self._on_state, sensor, lane=ipc.CONTROL
        )
        self.create_subscription(Twist, topics.CMD_VEL, self._on_cmd_vel, qos.RELIABLE)
        self.create_subscription(Float64, topics.APEX_HEIGHT, self._on_apex, qos.RELIABLE)
        self.create_subscription(Bool, topics.ESTOP, self._on_estop, qos.LATCHED)
        self.create_service(SetBool, '~/arm', self._on_arm)
        self.period = 1.0 / values['rate']
        group = MutuallyExclusiveCallbackGroup()
        if self.trigger == 'timer':
            ipc.create_timer(self, self.period, self._step, callback_group=group)
        else:  # no state: step anyway, so a stale state still makes it go safe and say so
            timeout = values['state_timeout']
            ipc.create_timer(self, timeout, self._step_if_silent, callback_group=group)
        self._torque_msg = JointTorqueCommand()  # refilled each step
        ipc.create_timer(self, 1.0, self._diagnostics)

    def _now(self) -> float:
        return now_seconds(self)

    def _on_parameters(self, params: list[Parameter]) -> SetParametersResult:
        updates = {p.name: p.value for p in params if p.name in PARAMETERS}
        if not updates:
            return SetParametersResult(successful=True)
        try:
            self.core.request_gains(self.core.latest_gains.with_updates(updates))
        except ControlError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _on_state(self, msg: RobotState) -> None:
        try:
            self.state = robot_state_to_estimate(msg, self.robot)
        except ControlError as exc:
            self.rejected_states += 1
            self.get_logger().warn(f'robot_state rejected: {exc}', throttle_duration_sec=1.0)
            return
        if self.trigger == 'state':
            self._step()

    def _step_if_silent(self) -> None:
        t = self._now()
        if self.state is None or t - self.state.stamp > self.core.gains.state_timeout:
            self._step()

    def _on_cmd_vel(self, msg: Twist) -> None:
        self._command('cmd_vel', self.core.set_speed_target, msg.linear.x)

    def _on_apex(self, msg: Float64) -> None:
        self._command('apex_height', self.core.set_apex_target, msg.data)

    def _command(self, topic: str, setter: Callable[[float], None], value: float) -> None:
        try:
            setter(value)
        except ControlError as exc:
            self.rejected_commands += 1
            self.get_logger().warn(f'{topic} rejected: {exc}', throttle_duration_sec=1.0)

    def _on_estop(self, msg: Bool) -> None:
        self.core.set_estop(bool(msg.data))

    def _on_arm(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        response.success, response.message = self.core.arm(bool(request.data))
        return response

    def _step(self) -> None:
        start = time.perf_counter()
        t = self._now()
        tau, status = self.core.step(t, self.state)
        if self.state is not None:
            self.torque_pub.publish(fill_torque_command(self._torque_msg, t, tau))
        if self.step_count % self.status_every == 0:
            self.status_pub.publish(fill_status(ControllerStatus(), status))
        elapsed = time.perf_counter() - start
        self.step_count += 1
        self.step_times.append(elapsed)
        if elapsed > self.period:
            status.step_overruns += 1

    def _diagnostics(self) -> None:
        level, message, values = controller_diagnostics(
            self.core.status, self.step_count, self.rejected_states, self.rejected_commands
        )
        values.update(self.actuator_params)
        self.diag_pub.publish(diagnostics(self, [(level, 'controller', message, 'jimi', values)]))


def main(args: list[str] | None = None) -> int:
    """Run the node: init, spin (the suite's executor), shut down (Jazzy shape)."""
    return run_node(CentroidalControllerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
