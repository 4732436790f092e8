"""Tiny nodes that exercise the launcher: ``heartbeat`` and ``relay`` (not robot software).

- ``heartbeat`` publishes std_msgs/String on ``heartbeat`` every ``period`` s with the text
  ``<node fqn> <count> <pid> <send time>`` (CLOCK_MONOTONIC ns, shared by the processes of
  one machine: a receiver computes the latency); ``exit_after`` > 0 s makes it exit with
  ``exit_code`` (a node that dies by itself); the extra argument ``--ignore-sigint`` (before
  ``--ros-args``) makes it ignore SIGINT, so the launcher has to escalate to SIGTERM.
- ``relay`` republishes every String from ``input`` on ``output`` as
  ``<relay fqn> <pid> <received text>``: two nodes composed in one container exchange
  messages, and the PIDs in the text show they share one process.

Both classes follow the composition plugin contract (``Class(**kwargs)`` -> ``Node``).
"""

import os
import signal
import sys
import time
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import String


class _ExitRequestError(Exception):
    """Raised inside a callback to leave spin with an exit code."""

    def __init__(self, code: int) -> None:
        super().__init__(code)
        self.code = code


class Heartbeat(Node):
    """Publishes ``<fqn> <count> <pid> <monotonic ns>`` on ``heartbeat`` every ``period`` s."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('heartbeat', **kwargs)
        period = self.declare_parameter(
            'period',
            0.1,
            ParameterDescriptor(
                description='publication period, s',
                floating_point_range=[FloatingPointRange(from_value=0.001, to_value=10.0)],
                read_only=True,
            ),
        ).value
        self.exit_after = float(
            self.declare_parameter(
                'exit_after',
                0.0,
                ParameterDescriptor(
                    description='exit after this many seconds (node clock); 0 = never',
                    floating_point_range=[FloatingPointRange(from_value=0.0, to_value=3600.0)],
                ),
            ).value
        )
        self.exit_code = int(
            self.declare_parameter(
                'exit_code',
                3,
                ParameterDescriptor(
                    description='process exit code used by exit_after',
                    integer_range=[IntegerRange(from_value=0, to_value=255)],
                ),
            ).value
        )
        if not 0.001 <= period <= 10.0:
            raise ValueError(f'parameter period={period} s outside [0.001, 10.0] s')
        self.count = 0
        self.pub = self.create_publisher(String, 'heartbeat', 10)
        self.start = self.get_clock().now()
        self.timer = self.create_timer(period, self._tick)

    def _tick(self) -> None:
        self.count += 1
        fqn = self.get_fully_qualified_name()
        self.pub.publish(String(data=f'{fqn} {self.count} {os.getpid()} {time.monotonic_ns()}'))
        if self.exit_after > 0.0:
            elapsed = (self.get_clock().now() - self.start).nanoseconds * 1e-9  # s
            if elapsed >= self.exit_after:
                self.get_logger().info(f'exit_after={self.exit_after} s reached: exiting')
                raise _ExitRequestError(self.exit_code)


class Relay(Node):
    """Republishes ``input`` on ``output`` as ``<fqn> <pid> <received text>``."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('relay', **kwargs)
        self.pub = self.create_publisher(String, 'output', 10)
        self.sub = self.create_subscription(String, 'input', self._on_input, 10)

    def _on_input(self, msg: String) -> None:
        self.pub.publish(
            String(data=f'{self.get_fully_qualified_name()} {os.getpid()} {msg.data}')
        )


def _run(cls: type[Heartbeat] | type[Relay], args: list[str] | None) -> int:
    argv = list(sys.argv if args is None else args)
    ignore_sigint = '--ignore-sigint' in argv
    if ignore_sigint:
        argv.remove('--ignore-sigint')
        rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    else:
        rclpy.init(args=argv)
    node = cls()
    code = 0
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except _ExitRequestError as exc:
        code = exc.code
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return code


def heartbeat_main(args: list[str] | None = None) -> int:
    """Entry point of the ``heartbeat`` executable."""
    return _run(Heartbeat, args)


def relay_main(args: list[str] | None = None) -> int:
    """Entry point of the ``relay`` executable."""
    return _run(Relay, args)
