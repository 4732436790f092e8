"""``jimi launch <name|path.yaml> [arg:=value ...] [--show-args] [--dry-run]``.

Reads a ROS 2 YAML launch file (``jimi_bringup/launch/<name>.launch.yaml`` or a path), checks it
and its arguments before anything starts, then runs every node as its own process (or composed
in a container) until Ctrl-C, a required node's death, or the end of every process.
Exit codes: 0 clean, 1 a required node died or a process failed, 2 a bad description/argument.
"""

from __future__ import annotations

import argparse
from datetime import datetime
import os
from pathlib import Path
import shlex
import sys
from typing import TextIO

from jimi_bringup.launching.description import Description, load_description
from jimi_bringup.launching.errors import LaunchError
from jimi_bringup.launching.packages import (
    LAUNCH_SUFFIX,
    available_launch_files,
    find_launch_file,
)
from jimi_bringup.launching.process_manager import ProcessManager
from jimi_bringup.launching.resolve import (
    LaunchPlan,
    bind_arguments,
    parse_cli_arguments,
    resolve,
)

HELP = 'Launch a set of nodes from a ROS 2 YAML launch file (like ros2 launch).'
EXIT_BAD_INPUT = 2


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``jimi launch``."""
    parser.add_argument(
        'description', help='launch file: a name in jimi_bringup/launch (robot) or a path'
    )
    parser.add_argument(
        'launch_arguments',
        nargs=argparse.REMAINDER,
        metavar='arg:=value',
        help='launch arguments (the options below may also come after them)',
    )
    parser.add_argument(
        '--show-args', action='store_true', help='list the arguments of the description and exit'
    )
    parser.add_argument(
        '--dry-run',
        action='store_true',
        help='validate and print the processes and commands that would start, start nothing',
    )
    parser.add_argument(
        '--log-dir',
        default=None,
        metavar='DIR',
        help="also write each node's output to DIR/<node>.log (default: "
        "$ROS_LOG_DIR or ~/.ros/log, then jimi_launch/<time>-<description>; '' = no files)",
    )
    parser.add_argument(
        '--color',
        choices=('auto', 'always', 'never'),
        default='auto',
        help='colour the per-node output prefixes (auto: when stdout is a terminal)',
    )


def format_arguments(desc: Description) -> str:
    """The ``--show-args`` text: one block per argument (computed defaults also resolved)."""
    lines = [f'Arguments of {desc.path}' + (f' ({desc.description})' if desc.description else '')]
    if not desc.arguments:
        lines.append('  (none)')
    try:
        resolved = bind_arguments(desc, {}, os.environ)
    except LaunchError:
        resolved = {}  # a required argument without default: show the expressions only
    for decl in desc.arguments.values():
        default = '(required)' if decl.default is None else repr(decl.default)
        value = resolved.get(decl.name)
        if value is not None and value != decl.default:
            default += f'  (= {value!r} with the other defaults)'
        lines.append(f'  {decl.name}:={default}')
        if decl.description:
            lines.append(f'      {decl.description}')
        if decl.choices:
            lines.append(f'      choices: {" | ".join(decl.choices)}')
    return '\n'.join(lines)


def format_plan(plan: LaunchPlan) -> str:
    """The ``--dry-run`` text: arguments, then each process in start order with its command."""
    lines = [f'# {plan.description.path}']
    lines.append('# arguments: ' + ' '.join(f'{k}:={v}' for k, v in plan.arguments.items()))
    for i, proc in enumerate(plan.processes, 1):
        flags = [proc.kind]
        if proc.required:
            flags.append('required')
        if proc.respawn:
            retries = 'unlimited' if proc.respawn_max_retries < 0 else proc.respawn_max_retries
            flags.append(f'respawn (delay {proc.respawn_delay:g} s, retries {retries})')
        lines.append(f'[{i}] {proc.label}: {", ".join(flags)}')
        for key, value in proc.env:
            lines.append(f'    env {key}={value}')
        if proc.kind == 'container':
            lines.append(f'    {shlex.join(proc.cmd[:3])} <spec of {len(proc.nodes)} nodes>')
            for node in proc.nodes:
                lines.append(f'    - {node.fqn} = {node.plugin}  {shlex.join(node.ros_args())}')
        else:
            lines.append(f'    {shlex.join(proc.cmd)}')
    for problem in plan.problems:
        lines.append(f'warning: {problem}')
    return '\n'.join(lines)


def _error(message: str, stream: TextIO) -> int:
    print(f'jimi launch: error: {message}', file=stream)
    return EXIT_BAD_INPUT


def split_options(args: argparse.Namespace) -> None:
    """Take this verb's options out of the ``arg:=value`` list.

    They may follow the launch arguments: argparse's REMAINDER keeps everything after the first.
    """
    rest: list[str] = []
    tokens = iter(args.launch_arguments)
    for token in tokens:
        if token in ('--dry-run', '--show-args'):
            setattr(args, token[2:].replace('-', '_'), True)
        elif token in ('--color', '--log-dir'):
            value = next(tokens, None)
            if value is None:
                raise LaunchError(f'{token} needs a value')
            if token == '--color' and value not in ('auto', 'always', 'never'):
                raise LaunchError(f'--color {value!r}: choose auto, always or never')
            setattr(args, token[2:].replace('-', '_'), value)
        else:
            rest.append(token)
    args.launch_arguments = rest


def run(args: argparse.Namespace) -> int:
    """Validate, then dry-run or launch; returns the exit code."""
    try:
        split_options(args)
    except LaunchError as exc:
        return _error(str(exc), sys.stderr)
    path = find_launch_file(args.description)
    if path is None:
        names = ', '.join(available_launch_files()) or '(none found)'
        return _error(
            f'no launch file {args.description!r} (shipped: {names}; or give a path)',
            sys.stderr,
        )
    try:
        desc = load_description(path)
        if args.show_args:
            print(format_arguments(desc))
            return 0
        plan = resolve(desc, parse_cli_arguments(args.launch_arguments))
    except LaunchError as exc:
        return _error(str(exc), sys.stderr)
    if args.dry_run:
        print(format_plan(plan))
        return 0
    if plan.problems:
        return _error(
            'cannot launch, nothing was started:\n  ' + '\n  '.join(plan.problems), sys.stderr
        )
    if not plan.processes:
        print('jimi launch: nothing to launch (every action is disabled)', file=sys.stderr)
        return 0
    colour = {'auto': None, 'always': True, 'never': False}[args.color]
    return ProcessManager(plan.processes, colour=colour, log_dir=log_dir(args, path)).run()


def log_dir(args: argparse.Namespace, path: Path) -> Path | None:
    """Where the per-node log files go (None: ``--log-dir ''``), like ros2 launch's."""
    if args.log_dir is not None:
        return Path(args.log_dir) if args.log_dir else None
    root = os.environ.get('ROS_LOG_DIR') or str(
        Path(os.environ.get('ROS_HOME', Path.home() / '.ros')) / 'log'
    )
    stamp = datetime.now().strftime('%Y%m%d-%H%M%S')
    name = path.name.removesuffix(LAUNCH_SUFFIX)
    return Path(root) / 'jimi_launch' / f'{stamp}-{name}-{os.getpid()}'
