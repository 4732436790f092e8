"""Parameter tables declared on a node, one ParameterDescriptor per entry.

Each entry: name -> (default, description with unit, (low, high) range or None, read_only). A
node's core validates the values again, so a value set by a YAML file that bypasses the
descriptor's range is still refused with its allowed range.
"""

from __future__ import annotations

from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.node import Node

Spec = tuple[Any, str, tuple[float, float] | None, bool]


def declare(node: Node, table: dict[str, Spec]) -> dict[str, Any]:
    """Declare every parameter of the table on the node; returns name -> value."""
    values = {}
    for name, (default, text, bounds, read_only) in table.items():
        desc = ParameterDescriptor(description=text, read_only=read_only)
        if bounds is not None and isinstance(default, bool):
            pass
        elif bounds is not None and isinstance(default, int):
            desc.integer_range = [IntegerRange(from_value=int(bounds[0]), to_value=int(bounds[1]))]
        elif bounds is not None:
            desc.floating_point_range = [
                FloatingPointRange(from_value=float(bounds[0]), to_value=float(bounds[1]))
            ]
        values[name] = node.declare_parameter(name, default, desc).value
    return values
