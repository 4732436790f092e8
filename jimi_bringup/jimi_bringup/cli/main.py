"""Entry point of the `jimi` command-line tool.

Verbs are discovered, not registered: every module ``jimi_bringup/cli/verb_<name>.py`` that
exposes

- ``HELP: str`` (one line, shown by ``jimi --help``),
- ``add_arguments(parser: argparse.ArgumentParser) -> None``,
- ``run(args: argparse.Namespace) -> int`` (the process exit code),
- optionally ``GROUP``: ``'ros2'`` (default; the verbs shaped like ros2cli's: run, topic,
  bag, ...) or ``'project'`` (the suite's own tools: demo, plot, sysid, bench),

becomes ``jimi <name>`` (underscores in ``<name>`` become dashes). ``jimi <name> ...`` imports
only that verb's module, so one verb's heavy imports do not slow the others down; ``jimi
--help`` imports all. A verb module that fails to import does not break the other verbs:
``jimi --help`` lists it as broken with the reason, and ``jimi <name>`` reports the import
error and exits 2. ``jimi --help`` lists the two groups apart; the project verbs are also
``ros2 jimi <verb>`` on a full ROS 2 install (``ros2_extension.py``).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from dataclasses import dataclass
import importlib
import pkgutil
import sys
import types

from jimi_bringup import cli as _cli_pkg
from jimi_bringup.cli.errors import CliError

VERB_PREFIX = 'verb_'
EXIT_USAGE = 2
ROS2, PROJECT = 'ros2', 'project'
GROUP_TITLES = {
    ROS2: 'ROS 2-shaped verbs (as ros2cli: ros2 run, ros2 topic, ...)',
    PROJECT: 'JIMI project verbs (also `ros2 jimi <verb>` where ros2cli is installed)',
}


@dataclass(frozen=True)
class Verb:
    """One discovered verb: its name, and its module or the reason it could not be loaded."""

    name: str
    module: types.ModuleType | None
    problem: str = ''
    group: str = ROS2


def verb_module_names(package: types.ModuleType = _cli_pkg) -> list[str]:
    """Names of the ``verb_*`` modules of ``package`` (default ``jimi_bringup.cli``), sorted."""
    return sorted(
        info.name
        for info in pkgutil.iter_modules(package.__path__)
        if info.name.startswith(VERB_PREFIX) and not info.ispkg
    )


def discover_verbs(
    package: types.ModuleType = _cli_pkg, only: str | None = None
) -> dict[str, Verb]:
    """Import the verb modules (just ``only``'s, if given and it exists).

    A module missing the verb contract, or failing to import, is reported, not fatal.
    """
    verbs: dict[str, Verb] = {}
    names = verb_module_names(package)
    wanted = VERB_PREFIX + only.replace('-', '_') if only else None
    if wanted in names:
        names = [wanted]
    for module_name in names:
        name = module_name[len(VERB_PREFIX) :].replace('_', '-')
        try:
            module = importlib.import_module(f'{package.__name__}.{module_name}')
        except (ImportError, SyntaxError) as exc:  # a broken verb must not break the tool
            verbs[name] = Verb(name, None, f'cannot import {module_name}: {exc}')
            continue
        missing = [
            attr
            for attr, kind in (('HELP', str), ('add_arguments', None), ('run', None))
            if not hasattr(module, attr)
            or (kind is not None and not isinstance(getattr(module, attr), kind))
            or (kind is None and not callable(getattr(module, attr)))
        ]
        group = getattr(module, 'GROUP', ROS2)
        if missing:
            verbs[name] = Verb(name, None, f'{module_name} lacks {", ".join(missing)}')
        elif group not in GROUP_TITLES:
            allowed = ', '.join(repr(g) for g in GROUP_TITLES)
            verbs[name] = Verb(
                name, None, f'{module_name} has GROUP {group!r}; allowed: {allowed}'
            )
        else:
            verbs[name] = Verb(name, module, group=group)
    return verbs


class _GroupedHelpParser(argparse.ArgumentParser):
    """The top-level parser: its help lists the verbs by group."""

    verbs: dict[str, Verb]

    def format_help(self) -> str:
        """Usage, then each group's verbs with their one-line help."""
        lines = [self.format_usage().rstrip(), '', self.description or '']
        width = max((len(n) for n in self.verbs), default=0) + 2
        for group, title in GROUP_TITLES.items():
            lines += ['', f'{title}:']
            for name, verb in self.verbs.items():
                if verb.group == group:
                    text = verb.module.HELP if verb.module else f'(unavailable: {verb.problem})'
                    lines.append(f'  {name.ljust(width)}{text}')
        lines += ['', '`jimi <verb> --help` for the options of a verb.', '']
        return '\n'.join(lines)


def build_parser(verbs: dict[str, Verb]) -> argparse.ArgumentParser:
    """The top-level parser with one sub-parser per verb."""
    parser = _GroupedHelpParser(
        prog='jimi',
        description='JIMI command-line tool (run, topic, bag, ... like the ros2 CLI).',
    )
    parser.verbs = verbs
    # the verbs' own parsers are plain: the grouped help is the top level's only
    sub = parser.add_subparsers(
        dest='verb', metavar='<verb>', parser_class=argparse.ArgumentParser
    )
    for name, verb in verbs.items():
        if verb.module is None:
            sub.add_parser(name, help=f'(unavailable: {verb.problem})')
            continue
        verb_parser = sub.add_parser(name, help=verb.module.HELP, description=verb.module.HELP)
        verb.module.add_arguments(verb_parser)
    return parser


def main(argv: Sequence[str] | None = None, package: types.ModuleType = _cli_pkg) -> int:
    """Parse ``argv`` (default ``sys.argv[1:]``), run the verb, return its exit code."""
    args_list = list(sys.argv[1:] if argv is None else argv)
    # `jimi <verb> ...` imports only that verb's module (fast start); --help imports all
    first = args_list[0] if args_list and not args_list[0].startswith('-') else None
    verbs = discover_verbs(package, only=first)
    parser = build_parser(verbs)
    args = parser.parse_args(args_list)
    if args.verb is None:
        parser.print_help()
        return EXIT_USAGE
    verb = verbs[args.verb]
    if verb.module is None:
        print(f'jimi {args.verb}: {verb.problem}', file=sys.stderr)
        return EXIT_USAGE
    try:
        code = verb.module.run(args)
    except CliError as exc:
        print(f'jimi {args.verb}: error: {exc}', file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        return 130
    return int(code)


if __name__ == '__main__':
    sys.exit(main())
