"""``jimi run <package> <executable> [args...] [--ros-args ...]``: like ``ros2 run``."""

from __future__ import annotations

import argparse
import os
import sys

from jimi_bringup.cli import ament

HELP = 'Run an executable of a package of the workspace (like ros2 run).'


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``jimi run``."""
    parser.add_argument('package', help='package name, e.g. jimi_bringup')
    parser.add_argument('executable', help='executable of the package, e.g. talker')
    parser.add_argument(
        'argv',
        nargs=argparse.REMAINDER,
        help='arguments passed to the executable unchanged (including --ros-args ...)',
    )
    parser.add_argument(
        '--prefix',
        default='',
        help="command prefixed to the executable, e.g. 'gdb -ex run --args' (split on spaces)",
    )


def command(args: argparse.Namespace) -> list[str]:
    """The argv that ``jimi run`` executes (resolved through the ament index)."""
    path = ament.executable_path(args.package, args.executable)
    return [*args.prefix.split(), str(path), *args.argv]


def run(args: argparse.Namespace) -> int:
    """Replace this process by the executable (so signals reach it directly)."""
    argv = command(args)
    sys.stdout.flush()
    sys.stderr.flush()
    os.execvp(argv[0], argv)  # does not return
    return 0  # pragma: no cover
