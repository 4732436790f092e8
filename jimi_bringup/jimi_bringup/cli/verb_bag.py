"""``jimi bag record|info|play``: rosbag2 (MCAP) bags, like ``ros2 bag``."""

from __future__ import annotations

import argparse
import signal
import threading
import time
from types import FrameType

from jimi_bringup.bag.info import bag_info
from jimi_bringup.bag.player import BagPlayer
from jimi_bringup.bag.profiles import available_profiles, load_profile
from jimi_bringup.bag.recorder import BagRecorder
from jimi_bringup.cli.errors import CliError
from jimi_bringup.cli.graph import QOS_CHOICES
from jimi_common import realtime

HELP = 'Record, inspect and play rosbag2 bags in MCAP storage (like ros2 bag).'


def _flag(text: str) -> bool:
    """``--use-sim-time=true|false`` (a launch file passes the value of its argument)."""
    lowered = text.strip().lower()
    if lowered in ('true', '1'):
        return True
    if lowered in ('false', '0'):
        return False
    raise argparse.ArgumentTypeError(f'{text!r}: allowed true or false')


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Sub-commands of ``jimi bag``."""
    sub = parser.add_subparsers(dest='bag_command', metavar='<command>', required=True)
    p = sub.add_parser('record', help='record topics into a new bag folder')
    p.add_argument('-o', '--output', required=True, help='bag folder to create (must not exist)')
    p.add_argument('topics', nargs='*', help='topics to record (may appear later)')
    p.add_argument('-a', '--all', action='store_true', help='every topic, also ones that appear')
    p.add_argument(
        '--profile', default='', help=f'record profile ({", ".join(available_profiles())})'
    )
    p.add_argument('--duration', type=float, default=0.0, help='stop after S seconds (0 = Ctrl-C)')
    p.add_argument('--qos', choices=QOS_CHOICES, default='auto', help='default: match publishers')
    p.add_argument('--depth', type=int, default=1000, help='subscription queue length')
    p.add_argument(
        '--use-sim-time',
        nargs='?',
        const=True,
        default=False,
        type=_flag,
        help='stamp with /clock time (a launch file may say --use-sim-time=true|false)',
    )

    p = sub.add_parser('info', help='summary of a bag: topics, types, counts, duration')
    p.add_argument('bag', help='bag folder')

    p = sub.add_parser('play', help='republish a bag with its original timing')
    p.add_argument('bag', help='bag folder')
    p.add_argument('-r', '--rate', type=float, default=1.0, help='speed factor (2 = twice)')
    p.add_argument(
        '--clock',
        type=float,
        nargs='?',
        const=40.0,
        default=0.0,
        help='publish /clock at HZ (default 40 when given)',
    )
    p.add_argument('--topics', nargs='+', default=[], help='play only these topics')
    p.add_argument('-l', '--loop', action='store_true', help='play again and again')
    p.add_argument(
        '--wait-subscribers', type=float, default=0.0, help='wait up to S s for subscribers'
    )


def run(args: argparse.Namespace) -> int:
    """Dispatch to the sub-command."""
    handler = {'record': _record, 'info': _info, 'play': _play}[args.bag_command]
    return handler(args)


def _on_signals(stop: threading.Event) -> None:
    def handler(_signum: int, _frame: FrameType | None) -> None:
        stop.set()

    signal.signal(signal.SIGINT, handler)
    signal.signal(signal.SIGTERM, handler)


def _record(args: argparse.Namespace) -> int:
    if args.duration < 0.0:
        raise CliError(f'--duration {args.duration} must be >= 0')
    if args.topics and (args.all or args.profile):
        raise CliError('give topics, or -a, or --profile (not several)')
    profile = load_profile(args.profile) if args.profile else None
    recorder = BagRecorder(
        args.output,
        args.topics,
        all_topics=args.all,
        profile=profile,
        qos=args.qos,
        depth=args.depth,
        use_sim_time=args.use_sim_time,
    )
    stop = threading.Event()
    _on_signals(stop)
    recorder.start()
    realtime.enter_requested('recorder')  # the launch's realtime:= (jimi_common/realtime.py)
    what = 'all topics' if args.all else (f'profile {profile.name}' if profile else 'topics')
    print(f'recording {what} to {args.output} (Ctrl-C to stop)', flush=True)
    try:
        start = time.monotonic()
        while not stop.is_set() and not recorder.failure:
            left = args.duration - (time.monotonic() - start) if args.duration else 0.5
            if args.duration and left <= 0.0:
                break
            stop.wait(min(0.5, left))
    finally:
        summary = recorder.stop()
    print(summary.format(), flush=True)
    if summary.failure:
        raise CliError(f'the bag {args.output} is incomplete: {summary.failure}')
    return 0


def _info(args: argparse.Namespace) -> int:
    print(bag_info(args.bag).format(), flush=True)
    return 0


def _play(args: argparse.Namespace) -> int:
    player = BagPlayer(
        args.bag,
        rate=args.rate,
        topics=args.topics,
        clock_hz=args.clock,
        loop=args.loop,
        wait_subscribers=args.wait_subscribers,
    )
    stop = threading.Event()
    _on_signals(stop)

    def watch() -> None:
        stop.wait()
        player.stop()

    watcher = threading.Thread(target=watch, daemon=True)
    watcher.start()
    summary = player.run()
    stop.set()
    for topic, count in sorted(summary.published.items()):
        print(f'played {topic}: {count} messages', flush=True)
    for topic, reason in sorted(summary.skipped.items()):
        print(f'not played {topic}: {reason}', flush=True)
    if summary.clock_messages:
        print(f'/clock: {summary.clock_messages} messages', flush=True)
    return 0
