"""``ros2 jimi <verb>``: the project verbs as a ros2cli command extension.

On a full ROS 2 install ros2cli finds this class through the ``ros2cli.command`` entry point of
jimi_bringup's setup.py, so ``ros2 jimi plot ...``, ``ros2 jimi sysid ...`` run the same code
as ``jimi plot ...``. The ros2-shaped verbs (run, topic, bag, ...) are not offered here: there
ros2cli's own ``ros2 run``, ``ros2 topic``, ``ros2 bag`` do that job.
"""

from __future__ import annotations

import argparse
from typing import Any

from jimi_bringup.cli.errors import CliError
from jimi_bringup.cli.main import PROJECT, discover_verbs

try:  # a full ROS 2 install; here (PyPI wheels) ros2cli is absent and the class stands alone
    from ros2cli.command import CommandExtension
except ImportError:
    CommandExtension = object


class JimiCommand(CommandExtension):
    """JIMI project tools: demo, plot, sysid, bench."""

    def add_arguments(self, parser: argparse.ArgumentParser, cli_name: str) -> None:
        """One sub-parser per project verb, with the same options as ``jimi <verb>``."""
        self._verbs = {
            name: verb
            for name, verb in discover_verbs().items()
            if verb.module is not None and verb.group == PROJECT
        }
        sub = parser.add_subparsers(dest='jimi_verb', metavar='<verb>')
        for name, verb in self._verbs.items():
            assert verb.module is not None
            verb_parser = sub.add_parser(name, help=verb.module.HELP, description=verb.module.HELP)
            verb.module.add_arguments(verb_parser)
        self._parser = parser

    def main(self, *, parser: argparse.ArgumentParser, args: Any) -> int:
        """Run the chosen verb; its exit code."""
        name = getattr(args, 'jimi_verb', None)
        if name is None:
            parser.print_help()
            return 2
        module = self._verbs[name].module
        assert module is not None
        try:
            return int(module.run(args))
        except CliError as exc:
            print(f'ros2 jimi {name}: error: {exc}')
            return exc.exit_code
