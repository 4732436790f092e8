"""``jimi topic list|echo|hz|pub``: the ``ros2 topic`` verbs a JIMI user needs."""

from __future__ import annotations

import argparse
import queue
import threading
import time
from typing import Any

from rclpy.node import Node

from jimi_bringup.cli import conversions as conv
from jimi_bringup.cli.errors import CliError
from jimi_bringup.cli.graph import QOS_CHOICES, absolute, cli_node, qos_for, topic_types
from jimi_bringup.cli.graph import wait_for_topic as _wait
from jimi_bringup.cli.rate import RateMeter

HELP = 'Inspect and publish topics: list [-t], info, echo, hz, pub (like ros2 topic).'


def _positive(text: str) -> float:
    value = float(text)
    if not value > 0.0:
        raise argparse.ArgumentTypeError(f'{text} must be > 0')
    return value


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Sub-commands of ``jimi topic``."""
    sub = parser.add_subparsers(dest='topic_command', metavar='<command>', required=True)
    p = sub.add_parser('list', help='list the topics of the graph')
    p.add_argument('-t', '--show-types', action='store_true', help='also print each type')
    p.add_argument('--spin-time', type=_positive, default=1.0, help='discovery wait [s]')

    p = sub.add_parser('info', help='type, publishers and subscriptions of a topic')
    p.add_argument('topic')
    p.add_argument('-v', '--verbose', action='store_true', help='each endpoint with its QoS')
    p.add_argument('--timeout', type=_positive, default=5.0, help='wait for the topic [s]')

    p = sub.add_parser('echo', help='print messages of a topic as YAML')
    p.add_argument('topic')
    p.add_argument('--once', action='store_true', help='exit after the first message')
    p.add_argument('--count', type=int, default=0, help='exit after N messages (0 = never)')
    p.add_argument('--field', default='', help='print only this field, e.g. header.stamp')
    p.add_argument('--qos', choices=QOS_CHOICES, default='auto', help='default: match pubs')
    p.add_argument('--timeout', type=_positive, default=5.0, help='wait for the topic [s]')

    p = sub.add_parser('hz', help='print the message rate of a topic')
    p.add_argument('topic')
    p.add_argument('--window', type=int, default=10000, help='periods in the statistics')
    p.add_argument('--duration', type=_positive, default=None, help='exit after S seconds')
    p.add_argument('--qos', choices=QOS_CHOICES, default='auto')
    p.add_argument('--timeout', type=_positive, default=5.0, help='wait for the topic [s]')

    p = sub.add_parser('pub', help='publish a message given as YAML')
    p.add_argument('topic')
    p.add_argument('type', help='e.g. jimi_msgs/msg/ActuatorCommand or jimi_msgs/ActuatorCommand')
    p.add_argument('values', nargs='?', default='{}', help="YAML mapping, e.g. '{mode: 1}'")
    p.add_argument('-r', '--rate', type=_positive, default=1.0, help='publish rate [Hz]')
    group = p.add_mutually_exclusive_group()
    group.add_argument('-1', '--once', action='store_true', help='publish one message, exit')
    group.add_argument('-t', '--times', type=int, default=0, help='publish N messages, exit')
    p.add_argument('--qos', choices=QOS_CHOICES[1:], default='reliable')
    p.add_argument(
        '-w',
        '--wait-matching-subscriptions',
        type=int,
        default=None,
        help='wait for N subscriptions first (default 1 with --once/--times, else 0)',
    )
    p.add_argument('--max-wait', type=_positive, default=10.0, help='bound of that wait [s]')
    p.add_argument('--keep-alive', type=float, default=0.3, help='linger after the last [s]')


def run(args: argparse.Namespace) -> int:
    """Dispatch to the sub-command."""
    handler = {'list': _list, 'info': _info, 'echo': _echo, 'hz': _hz, 'pub': _pub}[
        args.topic_command
    ]
    return handler(args)


def _list(args: argparse.Namespace) -> int:
    with cli_node('jimi_topic_list') as node:
        # discovery has no end marker: wait spin_time, then on while the graph still grows
        # (bounded by 3 x spin_time), so a loaded machine still lists every topic
        start = time.monotonic()
        time.sleep(args.spin_time)
        known = topic_types(node)
        changed = time.monotonic()
        while time.monotonic() - changed < 0.5 and time.monotonic() - start < 3 * args.spin_time:
            time.sleep(0.1)
            now = topic_types(node)
            if now != known:
                known, changed = now, time.monotonic()
        for topic, types in sorted(known.items()):
            print(f'{topic} [{", ".join(types)}]' if args.show_types else topic, flush=True)
    return 0


def _endpoint_lines(kind: str, infos: list[Any]) -> list[str]:
    lines = [f'{kind} count: {len(infos)}']
    for info in infos:
        qos = info.qos_profile
        lines.append(
            f'  node {info.node_namespace.rstrip("/")}/{info.node_name}: '
            f'{qos.reliability.name.lower()}, {qos.durability.name.lower()}'
        )  # history / depth are not propagated by discovery
    return lines


# What rmw reports for an endpoint whose participant's node list has not arrived yet.
UNKNOWN_NODE_NAME = '_NODE_NAME_UNKNOWN_'
NODE_NAMES_WAIT = 3.0  # [s] longest wait for the endpoints' node names


def _endpoints(node: Node, topic: str) -> tuple[list[Any], list[Any]]:
    """Publishers and subscriptions of ``topic``, once their node names are known.

    Discovery announces an endpoint before its participant's node names (ros_discovery_info);
    until both have arrived rmw names the node _NODE_NAME_UNKNOWN_. Wait for the names, up to
    NODE_NAMES_WAIT s; after that, print what is known.
    """
    time.sleep(0.3)  # let the other endpoints of the topic be discovered too
    deadline = time.monotonic() + NODE_NAMES_WAIT
    while True:
        pubs = node.get_publishers_info_by_topic(topic)
        subs = node.get_subscriptions_info_by_topic(topic)
        named = all(info.node_name != UNKNOWN_NODE_NAME for info in (*pubs, *subs))
        if named or time.monotonic() >= deadline:
            return pubs, subs
        time.sleep(0.05)


def _info(args: argparse.Namespace) -> int:
    with cli_node('jimi_topic_info') as node:
        topic = absolute(args.topic)
        type_name = _wait(node, topic, args.timeout)
        pubs, subs = _endpoints(node, topic)
        print(f'Type: {type_name}')
        for kind, infos in (('Publisher', pubs), ('Subscription', subs)):
            lines = _endpoint_lines(kind, infos)
            print('\n'.join(lines if args.verbose else lines[:1]), flush=True)
    return 0


def _subscribe(node: Node, args: argparse.Namespace, callback: Any, *, raw: bool) -> None:
    topic = absolute(args.topic)
    type_name = _wait(node, topic, args.timeout)
    cls = conv.resolve_type(type_name)
    node.create_subscription(cls, topic, callback, qos_for(node, topic, args.qos), raw=raw)


def _echo(args: argparse.Namespace) -> int:
    if args.count < 0:
        raise CliError(f'--count {args.count} must be >= 0')
    limit = 1 if args.once else args.count
    inbox: queue.Queue[Any] = queue.Queue()
    with cli_node('jimi_topic_echo') as node:
        _subscribe(node, args, inbox.put, raw=False)
        shown = 0
        while limit == 0 or shown < limit:
            try:
                msg = inbox.get(timeout=0.2)
            except queue.Empty:
                continue
            value = conv.get_field(msg, args.field) if args.field else msg
            print(conv.to_yaml(value), flush=True)
            print('---', flush=True)
            shown += 1
    return 0


def _hz(args: argparse.Namespace) -> int:
    meter = RateMeter(args.window)
    lock = threading.Lock()
    with cli_node('jimi_topic_hz') as node:
        clock = node.get_clock()

        def on_message(_data: bytes) -> None:
            with lock:
                meter.add(clock.now().nanoseconds * 1e-9)

        _subscribe(node, args, on_message, raw=True)
        start = time.monotonic()
        while args.duration is None or time.monotonic() - start < args.duration:
            time.sleep(min(1.0, args.duration or 1.0))
            with lock:
                report = meter.report()
            print(report.format() if report else 'no new messages', flush=True)
    return 0 if meter.count else 1


def _pub(args: argparse.Namespace) -> int:
    cls = conv.resolve_type(args.type)
    data = conv.parse_yaml(args.values)
    conv.data_to_message(cls, data, now=lambda: 0)  # validate before touching DDS
    if args.times < 0:
        raise CliError(f'--times {args.times} must be >= 0')
    total = 1 if args.once else args.times
    wait_subs = args.wait_matching_subscriptions
    if wait_subs is None:
        wait_subs = 1 if total else 0
    with cli_node('jimi_topic_pub') as node:
        publisher = node.create_publisher(cls, absolute(args.topic), qos_for(node, '', args.qos))
        deadline = time.monotonic() + args.max_wait
        while publisher.get_subscription_count() < wait_subs:
            if time.monotonic() > deadline:
                print(
                    f'warning: {publisher.get_subscription_count()} of {wait_subs} matching '
                    f'subscriptions after {args.max_wait:g} s; publishing anyway',
                    flush=True,
                )
                break
            time.sleep(0.02)
        print('publisher: beginning loop', flush=True)
        clock = node.get_clock()
        period = 1.0 / args.rate
        next_time = time.monotonic()
        sent = 0
        while total == 0 or sent < total:
            msg = conv.data_to_message(cls, data, now=lambda: clock.now().nanoseconds)
            publisher.publish(msg)
            sent += 1
            print(f'publishing #{sent}: {msg}', flush=True)
            if total and sent >= total:
                break
            next_time += period
            time.sleep(max(0.0, next_time - time.monotonic()))
        time.sleep(max(0.0, args.keep_alive))
    return 0
