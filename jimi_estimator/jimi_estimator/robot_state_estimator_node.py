"""robot_state_estimator: planar robot state from Vicon + joint angles (thin wrapper).

Subscribes vicon/<body>/pose (geometry_msgs/PoseStamped, world, stamp = capture time) for
body, thigh, shank and the joint angles from joint_states (sensor_msgs/JointState) or, with
joint_source = actuators, from actuators/<name>/state (then it also publishes joint_states).
Publishes robot_state (jimi_msgs/RobotState) after each joint sample, at most at `rate` (a timer
covers silent joints), and diagnostics (~1 Hz) with rejected inputs and body switches.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from sensor_msgs.msg import JointState

from jimi_common import intra_process as ipc
from jimi_common import qos, topics
from jimi_common.clock import now_seconds
from jimi_common.executor import run_node
from jimi_description.params import link_summary
from jimi_estimator import warm_up
from jimi_estimator.conversions import (
    fill_joint_state,
    fill_robot_state,
    joint_efforts_from_joint_state,
    joints_from_joint_state,
    pose_from_msg,
    stamp_to_seconds,
)
from jimi_estimator.errors import MeasurementError
from jimi_estimator.node_diagnostics import diagnostic_array, robot_state_status
from jimi_estimator.node_params import robot_state_settings
from jimi_estimator.publish_schedule import PublishSchedule, every_period
from jimi_estimator.robot_state import BODIES, RobotStateEstimator
from jimi_msgs.msg import ActuatorState, RobotState  # type: ignore[attr-defined]


class RobotStateEstimatorNode(Node):
    """Wires RobotStateEstimator to the Vicon, joint and robot_state topics."""

    def __init__(self, **kwargs: Any):
        super().__init__('robot_state_estimator', **kwargs)
        settings = robot_state_settings(self)
        self.joint_source = settings.joint_source
        params, config = settings.params, settings.config
        self.link_params = link_summary(params)
        if config.backend == 'compiled':
            warm_up.robot_state(params, config)
        self.core = RobotStateEstimator(params, config)
        self.rejected = 0
        sensor = qos.SENSOR

        def subscribe(msg_type: Any, topic: str, callback: Callable[[Any], None]) -> None:
            ipc.create_subscription(self, msg_type, topic, callback, sensor, lane=ipc.CONTROL)

        for body in BODIES:
            subscribe(PoseStamped, topics.vicon_pose(body), self._on_pose(body))
        self.joint_pub = None
        self._actuator_angles: dict[str, tuple[float, float]] = {}
        if self.joint_source == 'joint_states':
            subscribe(JointState, topics.JOINT_STATES, self._on_joints)
        else:
            self.joint_pub = ipc.create_publisher(self, JointState, topics.JOINT_STATES, sensor)
            for name in ('hip', 'knee'):
                subscribe(ActuatorState, topics.actuator_state(name), self._on_actuator(name))
        self.pub = ipc.create_publisher(self, RobotState, topics.ROBOT_STATE, sensor)
        self._state_msg = RobotState()  # refilled: in-process subscribers read it in the callback
        self.diag_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, qos.RELIABLE)
        self._schedule = PublishSchedule(settings.rate, config.joints_timeout)
        self._stop_check = every_period(self, self._schedule.period, self._publish_if_silent)
        ipc.create_timer(self, 1.0, self._diagnostics)

    def destroy_node(self) -> None:
        """Stop the silence check (on the container's I/O loop), then destroy."""
        self._stop_check()
        super().destroy_node()

    def _reject(self, what: str, exc: Exception) -> None:
        self.rejected += 1
        self.get_logger().warn(f'{what} rejected: {exc}', throttle_duration_sec=1.0)

    def _on_pose(self, body: str) -> Callable[[PoseStamped], None]:
        def callback(msg: PoseStamped) -> None:
            try:
                self.core.add_pose(pose_from_msg(body, msg))
            except MeasurementError as exc:
                self._reject(topics.vicon_pose(body), exc)

        return callback

    def _on_joints(self, msg: JointState) -> None:
        try:
            s = joints_from_joint_state(msg)
            # measured joint torques (effort) give the contact force that ends a stance
            efforts = joint_efforts_from_joint_state(msg)
            self.core.add_joints(s.t, s.hip, s.knee, s.rates, efforts)
        except MeasurementError as exc:
            self._reject('joint_states', exc)
            return
        self._after_joints()

    def _on_actuator(self, name: str) -> Callable[[ActuatorState], None]:
        def callback(msg: ActuatorState) -> None:
            t, angle = stamp_to_seconds(msg.header.stamp), float(msg.joint_angle)
            self._actuator_angles[name] = (t, angle)
            if name != 'knee' or 'hip' not in self._actuator_angles:
                return
            hip = self._actuator_angles['hip'][1]
            try:
                self.core.add_joints(t, hip, angle)
            except MeasurementError as exc:
                self._reject('actuators/*/state', exc)
                return
            if self.joint_pub is not None:
                self.joint_pub.publish(fill_joint_state(JointState(), t, hip, angle))
            self._after_joints()

        return callback

    def _publish_if_silent(self) -> None:
        """The periodic check: under sim time at every period, else while joints are silent."""
        t = now_seconds(self)
        active = getattr(self.get_clock(), 'ros_time_is_active', False)  # a ROSClock on /clock
        if active or self._schedule.silent(t):
            self._publish()

    def _after_joints(self) -> None:
        self._schedule.last_joints = now_seconds(self)
        self._publish()

    def _publish(self) -> None:
        t = now_seconds(self)
        if not self._schedule.due(t):
            return
        est = self.core.estimate(t)
        if est is not None:
            self._schedule.last_pub = t
            self.pub.publish(fill_robot_state(self._state_msg, est))

    def _diagnostics(self) -> None:
        status = robot_state_status(self.core, self.rejected, self.link_params)
        self.diag_pub.publish(diagnostic_array(self, [status]))


def main(args: list[str] | None = None) -> int:
    """Run the node (the Jazzy main shape)."""
    return run_node(RobotStateEstimatorNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
