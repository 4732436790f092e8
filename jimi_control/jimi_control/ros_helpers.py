"""Small rclpy helpers shared by the jimi_control nodes (parameter descriptors, diagnostics)."""

from __future__ import annotations

from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.node import Node


def float_descriptor(text: str, low: float, high: float, read_only: bool) -> ParameterDescriptor:
    """A double parameter with its closed range."""
    return ParameterDescriptor(
        description=text,
        read_only=read_only,
        floating_point_range=[FloatingPointRange(from_value=low, to_value=high, step=0.0)],
    )


def int_descriptor(text: str, low: int, high: int, read_only: bool) -> ParameterDescriptor:
    """An integer parameter with its closed range."""
    return ParameterDescriptor(
        description=text,
        read_only=read_only,
        integer_range=[IntegerRange(from_value=low, to_value=high, step=1)],
    )


def diagnostics(node: Node, entries: list[tuple[bytes, str, str, str, dict[str, Any]]]) -> Any:
    """A DiagnosticArray stamped now from (level, name, message, hardware_id, values)."""
    statuses = [
        DiagnosticStatus(
            level=level,
            name=f'{node.get_name()}: {name}',
            message=message,
            hardware_id=hardware_id,
            values=[KeyValue(key=k, value=str(v)) for k, v in values.items()],
        )
        for level, name, message, hardware_id, values in entries
    ]
    msg = DiagnosticArray(status=statuses)
    msg.header.stamp = node.get_clock().now().to_msg()
    return msg
