"""Declare a parameter table (jimi_sim.settings) on a node, with ParameterDescriptors."""

from __future__ import annotations

from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.node import Node

from jimi_sim.settings import Spec


def declare(node: Node, table: dict[str, Spec]) -> dict[str, Any]:
    """Declare every parameter of the table (description, range, read_only); name -> value."""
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
