"""``jimi service list|call``: like ``ros2 service`` (arm a node, reset the simulator, ...)."""

from __future__ import annotations

import argparse
import threading
import time
from typing import Any

from jimi_bringup.cli import conversions as conv
from jimi_bringup.cli.ament import close_matches
from jimi_bringup.cli.errors import CliError, UnknownTopicError
from jimi_bringup.cli.graph import absolute, cli_node

HELP = 'List and call services (like ros2 service): list [-t], call <service> <type> <yaml>.'


def _positive(text: str) -> float:
    value = float(text)
    if not value > 0.0:
        raise argparse.ArgumentTypeError(f'{text} must be > 0')
    return value


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Sub-commands of ``jimi service``."""
    sub = parser.add_subparsers(dest='service_command', metavar='<command>', required=True)
    p = sub.add_parser('list', help='list the services of the graph')
    p.add_argument('-t', '--show-types', action='store_true', help='also print each type')
    p.add_argument('--spin-time', type=_positive, default=1.0, help='discovery wait [s]')
    p = sub.add_parser('call', help='call a service with a request given as YAML')
    p.add_argument('service', help='e.g. /motor_board_driver/arm')
    p.add_argument('type', help='e.g. std_srvs/srv/SetBool or std_srvs/SetBool')
    p.add_argument('values', nargs='?', default='{}', help="request YAML, e.g. '{data: true}'")
    p.add_argument('--timeout', type=_positive, default=10.0, help='for the server and reply [s]')


def run(args: argparse.Namespace) -> int:
    """Dispatch to the sub-command."""
    return _list(args) if args.service_command == 'list' else _call(args)


def _list(args: argparse.Namespace) -> int:
    with cli_node('jimi_service_list') as node:
        time.sleep(args.spin_time)
        for name, types in sorted(node.get_service_names_and_types()):
            print(f'{name} [{", ".join(types)}]' if args.show_types else name, flush=True)
    return 0


def _call(args: argparse.Namespace) -> int:
    srv = conv.resolve_type(args.type, kind='srv')
    if not hasattr(srv, 'Request'):
        raise CliError(f'{args.type!r} is not a service type (no Request)')
    request = conv.data_to_message(srv.Request, conv.parse_yaml(args.values))
    name = absolute(args.service)
    with cli_node('jimi_service_call') as node:
        client = node.create_client(srv, name)
        if not client.wait_for_service(timeout_sec=args.timeout):
            known = sorted(n for n, _ in node.get_service_names_and_types())
            msg = f'service {name!r} is not available after {args.timeout:g} s'
            raise UnknownTopicError(msg + close_matches(name, known))
        print(f'requester: making request: {request}', flush=True)
        done = threading.Event()
        future = client.call_async(request)
        future.add_done_callback(lambda _f: done.set())
        if not done.wait(args.timeout):
            raise CliError(f'service {name!r} did not answer within {args.timeout:g} s')
        response: Any = future.result()
        if response is None:
            raise CliError(f'service {name!r} call failed: {future.exception()}')
        print('\nresponse:', flush=True)
        print(conv.to_yaml(response), flush=True)
    return 0
