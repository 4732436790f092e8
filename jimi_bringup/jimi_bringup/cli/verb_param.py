"""``jimi param list|get|set <node> ...``: a node's parameters, like ``ros2 param``."""

from __future__ import annotations

import argparse
import threading
from typing import Any

from rcl_interfaces.srv import GetParameters, ListParameters, SetParameters
from rclpy.node import Node
from rclpy.parameter import Parameter, parameter_value_to_python

from jimi_bringup.cli import conversions as conv
from jimi_bringup.cli.errors import CliError, UnknownTopicError
from jimi_bringup.cli.graph import absolute, cli_node

HELP = "Get and set a node's parameters (like ros2 param): list, get, set."
_TYPE_NAMES = {
    1: 'Boolean',
    2: 'Integer',
    3: 'Double',
    4: 'String',
    5: 'Byte array',
    6: 'Boolean array',
    7: 'Integer array',
    8: 'Double array',
    9: 'String array',
}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Sub-commands of ``jimi param``."""
    sub = parser.add_subparsers(dest='param_command', metavar='<command>', required=True)
    for name, text in (('list', 'parameter names'), ('get', 'one value'), ('set', 'set one')):
        p = sub.add_parser(name, help=text)
        p.add_argument('node', help='node name, e.g. /talker')
        if name != 'list':
            p.add_argument('name', help='parameter name')
        if name == 'set':
            p.add_argument('value', help='value as YAML: 5, 2.0, true, text, [1.0, 2.0]')
        p.add_argument('--timeout', type=float, default=10.0, help='wait for the node [s]')


def _call(node: Node, srv: Any, service: str, request: Any, timeout: float) -> Any:
    client = node.create_client(srv, service)
    if not client.wait_for_service(timeout_sec=timeout):
        raise UnknownTopicError(f'no parameter service {service!r} after {timeout:g} s (node up?)')
    done = threading.Event()
    future = client.call_async(request)
    future.add_done_callback(lambda _f: done.set())
    if not done.wait(timeout) or future.result() is None:
        raise CliError(f'{service!r} did not answer within {timeout:g} s')
    return future.result()


def run(args: argparse.Namespace) -> int:
    """Dispatch to the sub-command."""
    target = absolute(args.node)
    with cli_node('jimi_param') as node:
        if args.param_command == 'list':
            reply = _call(
                node,
                ListParameters,
                f'{target}/list_parameters',
                ListParameters.Request(),
                args.timeout,
            )
            for name in sorted(reply.result.names):
                print(f'  {name}', flush=True)
            return 0
        if args.param_command == 'get':
            reply = _call(
                node,
                GetParameters,
                f'{target}/get_parameters',
                GetParameters.Request(names=[args.name]),
                args.timeout,
            )
            value = reply.values[0] if reply.values else None
            if value is None or value.type == 0:
                raise CliError(f'node {target} has no parameter {args.name!r}')
            python_value = parameter_value_to_python(value)
            print(f'{_TYPE_NAMES.get(value.type, "Value")} value is: {python_value}', flush=True)
            return 0
        data = conv.parse_yaml(args.value)
        try:
            msg = Parameter(args.name, value=data).to_parameter_msg()
        except TypeError as exc:
            raise CliError(f'value {args.value!r} cannot be a parameter: {exc}') from None
        reply = _call(
            node,
            SetParameters,
            f'{target}/set_parameters',
            SetParameters.Request(parameters=[msg]),
            args.timeout,
        )
        result = reply.results[0]
        if not result.successful:
            raise CliError(f'setting {args.name} failed: {result.reason}')
        print('Set parameter successful', flush=True)
    return 0
