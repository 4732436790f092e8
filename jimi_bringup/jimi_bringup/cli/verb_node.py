"""``jimi node list|info``: the nodes of the graph and their endpoints, like ``ros2 node``."""

from __future__ import annotations

import argparse
import time
from typing import Any

from jimi_bringup.cli.ament import close_matches
from jimi_bringup.cli.errors import UnknownTopicError
from jimi_bringup.cli.graph import absolute, cli_node

HELP = "List the nodes of the graph, or one node's publishers, subscribers and services."


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Sub-commands of ``jimi node``."""
    sub = parser.add_subparsers(dest='node_command', metavar='<command>', required=True)
    p = sub.add_parser('list', help='fully qualified names of the nodes')
    p.add_argument('--spin-time', type=float, default=1.0, help='least discovery wait [s]')
    p.add_argument(
        '--timeout', type=float, default=5.0, help='longest wait for a first node to appear [s]'
    )
    p = sub.add_parser('info', help="a node's publishers, subscribers, services")
    p.add_argument('node', help='e.g. /talker')
    p.add_argument('--timeout', type=float, default=5.0, help='wait for the node [s]')


def _qualified(name: str, namespace: str) -> str:
    return f'{namespace.rstrip("/")}/{name}'


SETTLE = 0.3  # the node list is final once it has not changed for this long [s]


def _discovered(node: Any, own: str, spin_time: float, timeout: float) -> set[str]:
    """The other nodes of the graph, once discovery has settled.

    A new participant usually learns the graph in ~0.2 s, but Fast DDS sometimes needs the next
    periodic announcement (~3 s): the list waits at least `spin_time`, then until it has not
    changed for SETTLE s, and while it is still empty up to `timeout`.
    """
    start = time.monotonic()
    names: set[str] = set()
    changed = start
    while True:
        now = time.monotonic()
        current = {_qualified(n, ns) for n, ns in node.get_node_names_and_namespaces()} - {own}
        if current != names:
            names, changed = current, now
        settled = now - start >= spin_time and now - changed >= SETTLE
        if (settled and names) or now - start >= max(spin_time, timeout):
            return names
        time.sleep(0.05)


def run(args: argparse.Namespace) -> int:
    """Dispatch to the sub-command."""
    with cli_node('jimi_node') as node:
        own = node.get_fully_qualified_name()
        if args.node_command == 'list':
            for name in sorted(_discovered(node, own, args.spin_time, args.timeout)):
                print(name, flush=True)
            return 0
        target = absolute(args.node)
        deadline = time.monotonic() + args.timeout
        while True:
            pairs = {_qualified(n, ns): (n, ns) for n, ns in node.get_node_names_and_namespaces()}
            if target in pairs:
                break
            if time.monotonic() > deadline:
                known = sorted(set(pairs) - {own})
                msg = f'node {target!r} did not appear within {args.timeout:g} s'
                raise UnknownTopicError(msg + close_matches(target, known))
            time.sleep(0.05)
        time.sleep(0.3)  # let its endpoints be discovered too
        name, namespace = pairs[target]
        sections = (
            ('Subscribers', node.get_subscriber_names_and_types_by_node(name, namespace)),
            ('Publishers', node.get_publisher_names_and_types_by_node(name, namespace)),
            ('Service Servers', node.get_service_names_and_types_by_node(name, namespace)),
        )
        print(target, flush=True)
        for title, entries in sections:
            print(f'  {title}:', flush=True)
            for topic, types in sorted(entries):
                print(f'    {topic}: {", ".join(types)}', flush=True)
    return 0
