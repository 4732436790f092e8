"""`robot_tf_publisher` node: what robot_state_publisher gives RViz, from the estimated state.

JIMI's joint state is not enough for robot_state_publisher: the floating planar base (x, z,
theta_b) comes from Vicon through the state estimator. This node reads `robot_state`
(jimi_msgs/RobotState) and publishes, by ROS convention:

- `robot_description` (std_msgs/String, reliable + transient local): the URDF of
  jimi_description.urdf, once; a late RViz still gets it.
- `/tf_static` (tf2_msgs/TFMessage, transient local): the fixed shank -> foot joint.
- `/tf` (tf2_msgs/TFMessage): world -> base_x -> base_z -> body -> thigh -> shank, stamped with
  the state's stamp, at most `max_rate_hz` (a viewer needs ~50 Hz, not the estimator's 500).

A state with a non-finite coordinate is counted and skipped (diagnostics), never published.
"""

from __future__ import annotations

import math
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import TransformStamped
from rclpy.node import Node
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage

from jimi_bringup.launching.robot_frames import Frame, robot_frames
from jimi_bringup.launching.throttle import Throttle
from jimi_common import qos, topics
from jimi_common.executor import run_node
from jimi_common.params import Spec, declare
from jimi_common.stamps import from_time, set_stamp
from jimi_description.params import load_robot
from jimi_description.urdf import to_urdf
from jimi_msgs.msg import RobotState  # type: ignore[attr-defined]

PARAMS: dict[str, Spec] = {
    'robot': ('as_built', 'robot description: design, as_built or a YAML path', None, True),
    'max_rate_hz': (50.0, '/tf messages per second, at most [Hz]', (0.1, 1000.0), True),
    'diagnostics_period': (1.0, 'diagnostics publishing period [s]', (0.05, 60.0), True),
}
FIXED = {('shank', 'foot')}  # the URDF's fixed joints: /tf_static


def _fixed(frame: Frame) -> bool:
    return (frame.parent, frame.child) in FIXED


def transform(frame: Frame) -> TransformStamped:
    """A TransformStamped (no stamp) of one parent -> child frame."""
    t = TransformStamped()
    t.header.frame_id, t.child_frame_id = frame.parent, frame.child
    t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = (
        frame.translation
    )
    r = t.transform.rotation
    r.x, r.y, r.z, r.w = frame.rotation
    return t


def state_coordinates(msg: Any) -> tuple[float, float, float, float, float] | None:
    """(theta_shank, theta_thigh, theta_body [rad], foot_x, foot_z [m]), None if non-finite."""
    q = (msg.theta_shank, msg.theta_thigh, msg.theta_body, msg.foot_x, msg.foot_z)
    return q if all(math.isfinite(v) for v in q) else None


class RobotTfPublisher(Node):
    """robot_state -> /tf, plus the URDF and the fixed frames, latched."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('robot_tf_publisher', **kwargs)
        p = declare(self, PARAMS)
        self.robot = load_robot(p['robot'])
        self.throttle = Throttle(float(p['max_rate_hz']))
        self.counts = {'received': 0, 'published': 0, 'throttled': 0, 'non_finite': 0}
        self.description_pub = self.create_publisher(String, topics.ROBOT_DESCRIPTION, qos.LATCHED)
        self.description_pub.publish(String(data=to_urdf(self.robot)))
        self.static_pub = self.create_publisher(TFMessage, topics.TF_STATIC, qos.LATCHED)
        fixed = [f for f in robot_frames(self.robot, 0.0, 0.0, 0.0, 0.0, 0.0) if _fixed(f)]
        self._publish(self.static_pub, fixed, self.get_clock().now().nanoseconds * 1e-9)
        self.tf_pub = self.create_publisher(TFMessage, topics.TF, 10)
        self.diag = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, 10)
        self.create_subscription(RobotState, topics.ROBOT_STATE, self._on_state, qos.SENSOR)
        self.create_timer(float(p['diagnostics_period']), self._report)

    def _on_state(self, msg: Any) -> None:
        self.counts['received'] += 1
        q = state_coordinates(msg)
        if q is None:
            self.counts['non_finite'] += 1
            self.get_logger().warning('robot_state with a non-finite coordinate: skipped',
                                      throttle_duration_sec=5.0)  # fmt: skip
            return
        stamp = from_time(msg.header.stamp)
        if not self.throttle.admit('tf', stamp):
            self.counts['throttled'] += 1
            return
        moving = [f for f in robot_frames(self.robot, *q) if not _fixed(f)]
        self._publish(self.tf_pub, moving, stamp)
        self.counts['published'] += 1

    @staticmethod
    def _publish(pub: Any, frames: list[Frame], stamp: float) -> None:
        transforms = [transform(f) for f in frames]
        for t in transforms:
            set_stamp(t.header.stamp, stamp)
        pub.publish(TFMessage(transforms=transforms))

    def _report(self) -> None:
        bad = self.counts['non_finite']
        status = DiagnosticStatus(
            level=DiagnosticStatus.WARN if bad else DiagnosticStatus.OK,
            name=self.get_fully_qualified_name(),
            message=f'{bad} non-finite states skipped' if bad else 'ok',
            values=[KeyValue(key=k, value=str(v)) for k, v in self.counts.items()],
        )
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self.get_clock().now().to_msg()
        self.diag.publish(msg)


def main(args: list[str] | None = None) -> int:
    """Entry point of the ``robot_tf_publisher`` executable."""
    return run_node(RobotTfPublisher, args)
