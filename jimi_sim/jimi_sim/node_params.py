"""Declare a parameter table (jimi_sim.settings) on a node, with ParameterDescriptors.

The simulator's nodes declare their parameters exactly as the driver does (same table shape:
name -> (default, description, (low, high) | None, read_only)), so they share its function.
"""

from jimi_driver.node_params import declare

__all__ = ['declare']
