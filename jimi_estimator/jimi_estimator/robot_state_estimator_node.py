"""robot_state_estimator: planar robot state from Vicon + joint angles (thin wrapper).

Subscribes vicon/<body>/pose (geometry_msgs/PoseStamped, world, stamp = capture time) for
body, thigh, shank and the joint angles from joint_states (sensor_msgs/JointState) or, with
joint_source = actuators, from actuators/<name>/state (then it also publishes joint_states).
Publishes robot_state (jimi_msgs/RobotState) at `rate` from its own timer (callback group), and
diagnostics (~1 Hz) with rejected inputs and body switches.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
import rclpy
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import JointState

from jimi_description.executor import spin
from jimi_description.params import load_robot
from jimi_estimator.conversions import (
    fill_robot_state,
    joints_from_joint_state,
    pose_from_msg,
    seconds_to_stamp,
    stamp_to_seconds,
)
from jimi_estimator.errors import EstimatorParameterError, MeasurementError
from jimi_estimator.robot_state import BODIES, RobotStateEstimator, StateConfig
from jimi_msgs.msg import ActuatorState, RobotState  # type: ignore[attr-defined]

RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
_DOUBLES = {  # name: (default, low, high, description)
    'rate': (500.0, 1.0, 5000.0, 'robot_state publication rate [Hz]'),
    'pose_timeout': (0.03, 1e-4, 10.0, 'a body pose older than this is stale [s]'),
    'joints_timeout': (0.02, 1e-4, 10.0, 'joint angles older than this are stale [s]'),
    'switch_time_constant': (0.1, 1e-4, 10.0, 'decay of the body-switch offset [s]'),
    'accel_std': (2.0, 1e-3, 1e5, 'base white-acceleration noise [m/s^2, rad/s^2]'),
}


class RobotStateEstimatorNode(Node):
    """Wires RobotStateEstimator to the Vicon, joint and robot_state topics."""

    def __init__(self, **kwargs: Any):
        super().__init__('robot_state_estimator', **kwargs)
        ro = {'read_only': True}
        robot = self.declare_parameter(
            'robot', 'as_built', ParameterDescriptor(description='robot description', **ro)
        ).value
        self.joint_source = self.declare_parameter(
            'joint_source',
            'joint_states',
            ParameterDescriptor(description='joint_states or actuators', **ro),
        ).value
        values = {}
        for key, (default, low, high, text) in _DOUBLES.items():
            rng = FloatingPointRange(from_value=low, to_value=high, step=0.0)
            desc = ParameterDescriptor(description=text, floating_point_range=[rng], **ro)
            values[key] = float(self.declare_parameter(key, default, desc).value)
        if self.joint_source not in ('joint_states', 'actuators'):
            raise EstimatorParameterError(
                f'joint_source = {self.joint_source!r}: allowed joint_states, actuators'
            )
        rate = values.pop('rate')
        self.core = RobotStateEstimator(load_robot(robot), StateConfig(**values))
        self.rejected = 0
        sensor = qos_profile_sensor_data
        for body in BODIES:
            self.create_subscription(
                PoseStamped, f'vicon/{body}/pose', self._on_pose(body), sensor
            )
        self.joint_pub = None
        self._actuator_angles: dict[str, tuple[float, float]] = {}
        if self.joint_source == 'joint_states':
            self.create_subscription(JointState, 'joint_states', self._on_joints, sensor)
        else:
            self.joint_pub = self.create_publisher(JointState, 'joint_states', sensor)
            for name in ('hip', 'knee'):
                self.create_subscription(
                    ActuatorState, f'actuators/{name}/state', self._on_actuator(name), sensor
                )
        self.pub = self.create_publisher(RobotState, 'robot_state', sensor)
        self.diag_pub = self.create_publisher(DiagnosticArray, 'diagnostics', RELIABLE)
        group = MutuallyExclusiveCallbackGroup()
        self.create_timer(1.0 / rate, self._publish, callback_group=group)
        self.create_timer(1.0, self._diagnostics)

    def _reject(self, what: str, exc: Exception) -> None:
        self.rejected += 1
        self.get_logger().warn(f'{what} rejected: {exc}', throttle_duration_sec=1.0)

    def _on_pose(self, body: str) -> Callable[[PoseStamped], None]:
        def callback(msg: PoseStamped) -> None:
            try:
                self.core.add_pose(pose_from_msg(body, msg))
            except MeasurementError as exc:
                self._reject(f'vicon/{body}/pose', exc)

        return callback

    def _on_joints(self, msg: JointState) -> None:
        try:
            t, hip, knee, rates = joints_from_joint_state(msg)
            self.core.add_joints(t, hip, knee, rates)
        except MeasurementError as exc:
            self._reject('joint_states', exc)

    def _on_actuator(self, name: str) -> Callable[[ActuatorState], None]:
        def callback(msg: ActuatorState) -> None:
            t = stamp_to_seconds(msg.header.stamp)
            self._actuator_angles[name] = (t, float(msg.joint_angle))
            if name != 'knee' or 'hip' not in self._actuator_angles:
                return
            hip = self._actuator_angles['hip'][1]
            try:
                self.core.add_joints(t, hip, float(msg.joint_angle))
            except MeasurementError as exc:
                self._reject('actuators/*/state', exc)
                return
            if self.joint_pub is not None:
                js = JointState(name=['hip', 'knee'], position=[hip, float(msg.joint_angle)])
                seconds_to_stamp(t, js.header.stamp)
                self.joint_pub.publish(js)

        return callback

    def _publish(self) -> None:
        t = self.get_clock().now().nanoseconds * 1e-9
        est = self.core.estimate(t)
        if est is not None:
            self.pub.publish(fill_robot_state(RobotState(), est))

    def _diagnostics(self) -> None:
        array = DiagnosticArray()
        array.header.stamp = self.get_clock().now().to_msg()
        status = DiagnosticStatus(name='robot_state_estimator', hardware_id='robot')
        status.level = DiagnosticStatus.OK if self.rejected == 0 else DiagnosticStatus.WARN
        status.message = f'source {self.core.source or "none"}'
        values = {
            'rejected_inputs': self.rejected + self.core.rejected,
            'body_switches': self.core.switches,
            'source_body': self.core.source,
        }
        status.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        array.status.append(status)
        self.diag_pub.publish(array)


def main(args: list[str] | None = None) -> None:
    """Run the node (the Jazzy main shape)."""
    rclpy.init(args=args)
    node = RobotStateEstimatorNode()
    try:
        spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
