"""``jimi sysid BAG -o params.yaml [--actuator NAME] [--report FILE]``: HypoSEA identification.

A thin verb: the implementation is jimi_estimator.sysid_cli (also runnable on its own).
"""

from __future__ import annotations

import argparse

from jimi_estimator import sysid_cli

HELP = sysid_cli.HELP
GROUP = 'project'  # the suite's own tool, not a ros2cli verb


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``jimi sysid`` (those of jimi_estimator.sysid_cli)."""
    sysid_cli.add_arguments(parser)


def run(args: argparse.Namespace) -> int:
    """Run the identification."""
    return sysid_cli.run(args)
