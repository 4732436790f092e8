"""The pre-hopping demo: ``talker`` streams a synthetic HypoSEA state, ``listener`` checks it.

The talker moves the joint on ``theta_j(t) = A sin(2 pi f t)`` [rad] with a spring deflection
``theta_e(t) = 0.1 A cos(2 pi f t)`` [rad], and publishes the rotor angle of the HypoSEA
kinematics ``theta_r = G_er (G_je theta_j + theta_e)`` (thesis 4.31) and the spring torque
tau_ee(theta_e) (4.4) of the actuator's parameters (jimi_description). The listener recomputes
the joint angle from rotor angle and deflection and counts messages, sequence gaps and
inconsistent messages; both report on ``diagnostics`` (1 Hz) and keep running on bad data.

Topic: ``demo/actuator_state`` (jimi_msgs/ActuatorState, reliable, depth 10).
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from jimi_description.hyposea import joint_angle, rotor_angle, spring_torque
from jimi_description.params import HypoSeaParams, load_robot
from jimi_msgs.msg import ActuatorState  # type: ignore[attr-defined]

TOPIC = 'demo/actuator_state'
RATE_RANGE = (0.1, 2000.0)  # talker rate [Hz]


@dataclass(frozen=True)
class DemoSignal:
    """The synthetic motion (pure): amplitude [rad], frequency [Hz], actuator parameters."""

    amplitude: float
    frequency: float
    actuator: HypoSeaParams

    def __post_init__(self) -> None:
        if not 0.0 <= self.amplitude <= 1.5:
            raise ValueError(f'parameter amplitude = {self.amplitude} rad is outside [0, 1.5]')
        if not 0.0 <= self.frequency <= 50.0:
            raise ValueError(f'parameter frequency = {self.frequency} Hz is outside [0, 50]')

    def state(self, t: float) -> tuple[float, float, float, float]:
        """(theta_r, theta_e, theta_j [rad], tau_ee [N m]) at time ``t`` [s]."""
        phase = 2.0 * math.pi * self.frequency * t
        theta_j = self.amplitude * math.sin(phase)
        theta_e = 0.1 * self.amplitude * math.cos(phase)
        theta_r = float(rotor_angle(theta_j, theta_e, self.actuator))
        return theta_r, theta_e, theta_j, float(spring_torque(theta_e, self.actuator))


class StreamCheck:
    """Counts received messages, sequence gaps and kinematically inconsistent messages."""

    def __init__(self, actuator: HypoSeaParams, tolerance: float = 1e-9) -> None:
        self.actuator = actuator
        self.tolerance = tolerance  # |theta_j - (theta_r/G_er - theta_e)/G_je| allowed [rad]
        self.received = 0
        self.gaps = 0  # messages missing according to the sequence numbers
        self.inconsistent = 0
        self._last_seq: int | None = None

    def add(self, sequence: int, theta_r: float, theta_e: float, theta_j: float) -> bool:
        """Account for one message; True if it is consistent."""
        self.received += 1
        if self._last_seq is not None:
            step = (sequence - self._last_seq) % 2**32
            self.gaps += max(0, step - 1) if step < 2**31 else 0
        self._last_seq = sequence
        expected = float(joint_angle(theta_r, theta_e, self.actuator))
        ok = math.isfinite(theta_j) and abs(expected - theta_j) <= self.tolerance
        self.inconsistent += 0 if ok else 1
        return ok


def _descriptor(
    text: str, lo: float | None = None, hi: float | None = None, **kw: bool
) -> ParameterDescriptor:
    ranges = (
        [FloatingPointRange(from_value=lo, to_value=hi)]
        if lo is not None and hi is not None
        else []
    )
    return ParameterDescriptor(description=text, floating_point_range=ranges, **kw)


def _diagnostics(
    node: Node, level: bytes, message: str, values: dict[str, object]
) -> DiagnosticArray:
    status = DiagnosticStatus(level=level, name=node.get_fully_qualified_name(), message=message)
    status.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
    array = DiagnosticArray(status=[status])
    array.header.stamp = node.get_clock().now().to_msg()
    return array


class Talker(Node):
    """Publishes the DemoSignal as ActuatorState at ``rate`` Hz (node clock)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('talker', **kwargs)
        rate = self.declare_parameter(
            'rate', 50.0, _descriptor('publish rate [Hz]', *RATE_RANGE, read_only=True)
        ).value
        amp = self.declare_parameter(
            'amplitude', 0.5, _descriptor('joint amplitude [rad]', 0.0, 1.5, read_only=True)
        ).value
        freq = self.declare_parameter(
            'frequency', 0.5, _descriptor('joint frequency [Hz]', 0.0, 50.0, read_only=True)
        ).value
        name = self.declare_parameter(
            'actuator', 'knee', _descriptor('actuator of design.yaml', read_only=True)
        ).value
        if not RATE_RANGE[0] <= rate <= RATE_RANGE[1]:
            raise ValueError(f'parameter rate = {rate} Hz is outside {list(RATE_RANGE)}')
        robot = load_robot()
        if name not in robot.actuators:
            raise ValueError(
                f'parameter actuator = {name!r} is not one of {sorted(robot.actuators)}'
            )
        self.name = name
        self.signal = DemoSignal(amp, freq, robot.actuators[name])
        self.count = self.declare_parameter(
            'count', 0, ParameterDescriptor(description='messages to send, then stop (0 = no end)')
        ).value
        if self.count < 0:
            raise ValueError(f'parameter count = {self.count} must be >= 0')
        self.wait_subscribers = self.declare_parameter(
            'wait_subscribers',
            0,
            ParameterDescriptor(description='start sending once this many subscribers matched'),
        ).value
        if self.wait_subscribers < 0:
            raise ValueError(f'parameter wait_subscribers = {self.wait_subscribers} must be >= 0')
        self.sent = 0
        self.pub = self.create_publisher(ActuatorState, TOPIC, 10)
        self.diag = self.create_publisher(DiagnosticArray, 'diagnostics', 10)
        self.t0 = self.get_clock().now()
        self.create_timer(1.0 / rate, self.tick)
        self.create_timer(1.0, self.report)

    def report(self) -> None:
        """Publish the count sent ('done' once ``count`` are out)."""
        done = bool(self.count) and self.sent >= self.count
        values = {'sent': self.sent, 'count': self.count}
        message = 'done' if done else 'publishing'
        self.diag.publish(_diagnostics(self, DiagnosticStatus.OK, message, values))

    def tick(self) -> None:
        """Publish one state (until ``count`` are sent)."""
        if self.count and self.sent >= self.count:
            return
        if self.sent == 0 and self.pub.get_subscription_count() < self.wait_subscribers:
            self.t0 = self.get_clock().now()
            return
        now = self.get_clock().now()
        theta_r, theta_e, theta_j, tau = self.signal.state((now - self.t0).nanoseconds * 1e-9)
        msg = ActuatorState(
            name=self.name,
            sequence=self.sent % 2**32,
            board_time=(now - self.t0).nanoseconds * 1e-9,
        )
        msg.header.stamp = now.to_msg()
        msg.rotor_angle, msg.spring_deflection, msg.joint_angle, msg.spring_torque = (
            theta_r,
            theta_e,
            theta_j,
            tau,
        )
        msg.rotor_velocity = math.nan
        msg.calibrated = True
        self.pub.publish(msg)
        self.sent += 1


class Listener(Node):
    """Checks the talker's stream (StreamCheck) and reports on diagnostics."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('listener', **kwargs)
        name = self.declare_parameter(
            'actuator', 'knee', _descriptor('actuator of design.yaml', read_only=True)
        ).value
        robot = load_robot()
        if name not in robot.actuators:
            raise ValueError(
                f'parameter actuator = {name!r} is not one of {sorted(robot.actuators)}'
            )
        self.check = StreamCheck(robot.actuators[name])
        self.diag = self.create_publisher(DiagnosticArray, 'diagnostics', 10)
        self.create_subscription(ActuatorState, TOPIC, self.on_state, 10)
        self.create_timer(1.0, self.report)

    def on_state(self, msg: ActuatorState) -> None:
        """Check one message; log every one (the demo's visible output)."""
        ok = self.check.add(msg.sequence, msg.rotor_angle, msg.spring_deflection, msg.joint_angle)
        self.get_logger().info(
            f'heard {msg.name} seq {msg.sequence}: theta_j {msg.joint_angle:+.4f} rad, '
            f'tau_ee {msg.spring_torque:+.3f} N m' + ('' if ok else ' INCONSISTENT')
        )

    def report(self) -> None:
        """Publish the counts."""
        c = self.check
        level = DiagnosticStatus.OK if not (c.gaps or c.inconsistent) else DiagnosticStatus.WARN
        self.diag.publish(
            _diagnostics(
                self,
                level,
                'listening',
                {'received': c.received, 'gaps': c.gaps, 'inconsistent': c.inconsistent},
            )
        )


def _main(node_cls: type[Talker] | type[Listener]) -> None:
    rclpy.init()
    node = node_cls()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def talker_main() -> None:
    """Entry point ``talker``."""
    _main(Talker)


def listener_main() -> None:
    """Entry point ``listener``."""
    _main(Listener)
