"""``foxglove_bridge``: a Foxglove WebSocket live view of chosen topics (``foxglove:=true``).

Subscribes to ``topics`` (relative names resolve in the node's namespace; a topic is picked up
when its publisher appears) and forwards each message as JSON to a foxglove-sdk WebSocket
server on ``host``:``port``, at most ``max_rate_hz`` per topic (a browser cannot take 1 kHz
JSON; the throttle drops, and counts, the rest). Open Foxglove and connect to
``ws://host:port``. For the 3D panel it also sends the URDF of ``robot``
(jimi_description/urdf.py) on ``/robot_description`` every second, and the joint frames of
each forwarded ``robot_state`` on ``/tf`` (foxglove.FrameTransforms): add a URDF layer from
the topic /robot_description. ``mcap_path`` also writes what is forwarded to an MCAP file.
Counts of forwarded, throttled and unconvertible messages go to ``diagnostics`` every second.

Needs the ``foxglove-sdk`` package (pinned in requirements/runtime.txt); without it the node
exits at once with code 2 and says so.
"""

from collections.abc import Callable
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import IntegerRange, ParameterDescriptor, ParameterType
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data

from jimi_bringup.cli.conversions import message_to_data, resolve_type
from jimi_bringup.launching.errors import ProcessError
from jimi_bringup.launching.robot_frames import Frame, robot_frames
from jimi_bringup.launching.throttle import Throttle
from jimi_common.executor import run_node
from jimi_description.params import load_robot
from jimi_description.urdf import to_urdf

DEFAULT_TOPICS = [
    'joint_states', 'robot_state', 'controller/status', 'joint_torque_command',
    'actuators/hip/state', 'actuators/knee/state', 'actuators/hip/estimate',
    'actuators/knee/estimate', 'vicon/body/pose', 'simulator/ground_truth/robot_state',
]  # fmt: skip
# name: (default, description); every parameter is read-only (structural).
PARAMETERS: dict[str, tuple[Any, str]] = {
    'port': (8765, 'TCP port of the WebSocket server, 0 = any free port'),
    'host': ('127.0.0.1', 'address the server binds (0.0.0.0 = every interface)'),
    'topics': (DEFAULT_TOPICS, 'topics to forward (relative: in the node namespace)'),
    'max_rate_hz': (50.0, 'forwarded messages per second per topic, at most [Hz]'),
    'robot': ('design', 'robot drawn from robot_state: design, as_built or a YAML path'),
    'mcap_path': ('', "also write what is forwarded to this MCAP file ('' = no)"),
}
MISSING_SDK = (
    'foxglove-sdk is not installed: `pip install foxglove-sdk==0.30.3` (the version pinned in '
    'requirements/runtime.txt; `bash scripts/setup.sh` installs it), or launch with '
    'foxglove:=false'
)


class FoxgloveBridge(Node):
    """Forwards ROS topics to a Foxglove WebSocket server as JSON, plus URDF and /tf."""

    def __init__(self, **kwargs: Any) -> None:
        try:
            import foxglove
            import foxglove.channels
            import foxglove.messages
        except ImportError:
            raise ProcessError(MISSING_SDK) from None
        super().__init__('foxglove_bridge', **kwargs)
        p: dict[str, Any] = {}
        for name, (default, text) in PARAMETERS.items():
            desc = ParameterDescriptor(description=text, read_only=True)
            if name == 'port':
                desc.integer_range = [IntegerRange(from_value=0, to_value=65535)]
            if name == 'topics':
                desc.type = ParameterType.PARAMETER_STRING_ARRAY
            p[name] = self.declare_parameter(name, default, desc).value
        self.throttle = Throttle(float(p['max_rate_hz']))  # validates max_rate_hz
        self.robot = load_robot(p['robot'])
        self.urdf = {'data': to_urdf(self.robot)}
        self.fox = foxglove
        self.fox_context = foxglove.Context()
        self.mcap = (
            foxglove.open_mcap(p['mcap_path'], allow_overwrite=True, context=self.fox_context)
            if p['mcap_path'] else None
        )  # fmt: skip
        self.server = foxglove.start_server(
            name='jimi', host=p['host'], port=int(p['port']), context=self.fox_context
        )
        self.get_logger().info(f'Foxglove: connect to ws://{p["host"]}:{self.server.port}')
        self.description = foxglove.Channel(
            '/robot_description', message_encoding='json', context=self.fox_context
        )
        self.tf = foxglove.channels.FrameTransformsChannel('/tf', context=self.fox_context)
        self.state_topic = self.resolve_topic_name('robot_state')
        self.wanted = {self.resolve_topic_name(t): t for t in p['topics']}
        self.channels: dict[str, Any] = {}
        self.subs: dict[str, Any] = {}
        self.counts = {'forwarded': 0, 'throttled': 0, 'unconvertible': 0}
        self.diag = self.create_publisher(DiagnosticArray, 'diagnostics', 10)
        self.create_timer(1.0, self._scan_and_report)

    def _scan_and_report(self) -> None:
        self.description.log(self.urdf, log_time=self.get_clock().now().nanoseconds)
        types = dict(self.get_topic_names_and_types())
        for topic in self.wanted:
            if topic not in self.subs and types.get(topic):
                cls = resolve_type(types[topic][0])
                self.channels[topic] = self.fox.Channel(
                    topic, message_encoding='json', context=self.fox_context
                )
                self.subs[topic] = self.create_subscription(
                    cls, topic, self._forwarder(topic), qos_profile_sensor_data
                )
                self.get_logger().info(f'forwarding {topic} ({types[topic][0]})')
        status = DiagnosticStatus(
            level=DiagnosticStatus.OK, name=self.get_fully_qualified_name(),
            message=f'{len(self.subs)}/{len(self.wanted)} topics, port {self.server.port}',
            values=[KeyValue(key=k, value=str(v)) for k, v in self.counts.items()])  # fmt: skip
        if self.counts['unconvertible']:
            status.level = DiagnosticStatus.WARN
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self.get_clock().now().to_msg()
        self.diag.publish(msg)

    def _forwarder(self, topic: str) -> Callable[[Any], None]:
        return lambda msg: self._forward(topic, msg)

    def _forward(self, topic: str, msg: Any) -> None:
        now_ns = self.get_clock().now().nanoseconds  # node clock: sim time works
        if not self.throttle.admit(topic, now_ns * 1e-9):
            self.counts['throttled'] += 1
            return
        try:
            self.channels[topic].log(message_to_data(msg), log_time=now_ns)
            if topic == self.state_topic:
                frames = robot_frames(self.robot, msg.theta_shank, msg.theta_thigh,
                                      msg.theta_body, msg.foot_x, msg.foot_z)  # fmt: skip
                self.tf.log(self._transforms(frames), log_time=now_ns)
        except (TypeError, ValueError) as exc:
            self.counts['unconvertible'] += 1
            self.get_logger().warning(f'{topic}: cannot forward: {exc}', throttle_duration_sec=5)
            return
        self.counts['forwarded'] += 1

    def _transforms(self, frames: list[Frame]) -> Any:
        m = self.fox.messages
        return m.FrameTransforms(transforms=[
            m.FrameTransform(
                parent_frame_id=f.parent, child_frame_id=f.child,
                translation=m.Vector3(x=f.translation[0], y=f.translation[1], z=f.translation[2]),
                rotation=m.Quaternion(x=f.rotation[0], y=f.rotation[1], z=f.rotation[2],
                                      w=f.rotation[3]))
            for f in frames])  # fmt: skip

    def destroy_node(self) -> None:
        """Stop the server and close the MCAP file with the node."""
        self.server.stop()
        if self.mcap is not None:
            self.mcap.close()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Entry point of the ``foxglove_bridge`` executable."""
    return run_node(FoxgloveBridge, args, refuse=(ProcessError,), name='foxglove_bridge')
