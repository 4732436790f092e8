"""``foxglove_bridge``: a Foxglove WebSocket live view of chosen topics (``foxglove:=true``).

Subscribes to ``topics`` (relative names resolve in the node's namespace; a topic is picked up
when its publisher appears) and forwards each message as JSON to a foxglove-sdk WebSocket
server on ``host``:``port``, at most ``max_rate_hz`` per topic (a browser cannot take 1 kHz
JSON; the throttle drops, and counts, the rest). Open Foxglove and connect to
``ws://host:port``. ``mcap_path`` also writes what is forwarded to an MCAP file. Counts of
forwarded, throttled and unconvertible messages go to ``diagnostics`` every second.

Needs the ``foxglove-sdk`` package (pinned in requirements/runtime.txt); without it the node
exits at once with code 2 and says so.
"""

from collections.abc import Callable
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import IntegerRange, ParameterDescriptor, ParameterType
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data

from jimi_bringup.cli.conversions import message_to_data, resolve_type
from jimi_bringup.launching.errors import ProcessError
from jimi_bringup.launching.throttle import Throttle

DEFAULT_TOPICS = [
    'joint_states', 'robot_state', 'controller/status', 'joint_torque_command',
    'actuators/hip/state', 'actuators/knee/state', 'actuators/hip/estimate',
    'actuators/knee/estimate', 'vicon/body/pose', 'simulator/ground_truth/robot_state',
]  # fmt: skip
MISSING_SDK = (
    'foxglove-sdk is not installed: `pip install foxglove-sdk==0.30.3` (the version pinned in '
    'requirements/runtime.txt; `bash scripts/setup.sh` installs it), or launch with '
    'foxglove:=false'
)


class FoxgloveBridge(Node):
    """Forwards ROS topics to a Foxglove WebSocket server as JSON."""

    def __init__(self, **kwargs: Any) -> None:
        try:
            import foxglove
        except ImportError:
            raise ProcessError(MISSING_SDK) from None
        super().__init__('foxglove_bridge', **kwargs)
        ro = {'read_only': True}
        port = self.declare_parameter(
            'port',
            8765,
            ParameterDescriptor(
                description='TCP port of the WebSocket server (0 = any free port)',
                integer_range=[IntegerRange(from_value=0, to_value=65535)],
                **ro,
            ),
        ).value
        host = self.declare_parameter(
            'host',
            '127.0.0.1',
            ParameterDescriptor(
                description='address the server binds (0.0.0.0 = every interface)', **ro
            ),
        ).value
        topics = self.declare_parameter(
            'topics',
            DEFAULT_TOPICS,
            ParameterDescriptor(
                type=ParameterType.PARAMETER_STRING_ARRAY, description='topics to forward', **ro
            ),
        ).value
        rate = self.declare_parameter(
            'max_rate_hz',
            50.0,
            ParameterDescriptor(
                description='forwarded messages per second per topic, at most [Hz]', **ro
            ),
        ).value
        mcap_path = self.declare_parameter(
            'mcap_path',
            '',
            ParameterDescriptor(
                description="also write forwarded messages to this MCAP file ('' = no)", **ro
            ),
        ).value
        self.throttle = Throttle(float(rate))  # validates max_rate_hz
        self.fox = foxglove
        self.fox_context = foxglove.Context()
        self.mcap = (
            foxglove.open_mcap(mcap_path, allow_overwrite=True, context=self.fox_context)
            if mcap_path else None
        )  # fmt: skip
        self.server = foxglove.start_server(
            name='jimi', host=host, port=int(port), context=self.fox_context
        )
        self.get_logger().info(f'Foxglove: connect to ws://{host}:{self.server.port}')
        self.wanted = {self.resolve_topic_name(t): t for t in topics}
        self.channels: dict[str, Any] = {}
        self.subs: dict[str, Any] = {}
        self.counts = {'forwarded': 0, 'throttled': 0, 'unconvertible': 0}
        self.diag = self.create_publisher(DiagnosticArray, 'diagnostics', 10)
        self.create_timer(1.0, self._scan_and_report)

    def _scan_and_report(self) -> None:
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
            data = message_to_data(msg)
            self.channels[topic].log(data, log_time=now_ns)
        except (TypeError, ValueError) as exc:
            self.counts['unconvertible'] += 1
            self.get_logger().warning(f'{topic}: cannot forward: {exc}', throttle_duration_sec=5)
            return
        self.counts['forwarded'] += 1

    def destroy_node(self) -> None:
        """Stop the server and close the MCAP file with the node."""
        self.server.stop()
        if self.mcap is not None:
            self.mcap.close()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Entry point of the ``foxglove_bridge`` executable."""
    rclpy.init(args=args)
    try:
        node = FoxgloveBridge()
    except ProcessError as exc:
        print(f'foxglove_bridge: error: {exc}', flush=True)
        rclpy.try_shutdown()
        return 2
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0
