"""``jimi plot``: plot series of a bag, the thesis Fig 3.8 dashboard, or live topics.

- ``jimi plot --bag BAG --dashboard -o FILE.png``: the 16-panel dashboard (plotting.dashboard);
- ``jimi plot --bag BAG -o FILE.png [--csv FILE.csv] topic/field ...``: series of a bag;
- ``jimi plot --bag BAG --list``: the numeric fields of every topic of the bag;
- ``jimi plot topic/field ... [--headless -o FILE.png --duration S]``: live over DDS, in a
  window when a display exists, otherwise for ``--duration`` seconds into a PNG (and CSV).
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import sys
import time
from typing import Any

from jimi_bringup.cli import conversions as conv
from jimi_bringup.cli.errors import MessageFieldError
from jimi_bringup.plotting.errors import NothingToPlotError, PlotError, UnknownSeriesError
from jimi_bringup.plotting.series import Selector, check_field, message_stamp_ns, split_selector

# rosbags, matplotlib and pinocchio are imported when used: `jimi --help` imports every verb.
TIME_SOURCES = ('header', 'log')  # plotting.bagread.TIME_SOURCES
MISMATCH_WARN_J = 1.0
"""Warn when our T + V and the simulator's differ by more than this [J] (wrong --robot)."""

HELP = 'Plot topic fields of a bag or live, or the Fig 3.8 dashboard of a bag (--dashboard).'
GROUP = 'project'  # the suite's own tool, not a ros2cli verb


def _positive(text: str) -> float:
    value = float(text)
    if not value > 0.0:
        raise argparse.ArgumentTypeError(f'{text} must be > 0')
    return value


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``jimi plot``."""
    parser.add_argument('series', nargs='*', help='topic/field, e.g. robot_state/knee_angle')
    parser.add_argument('--bag', help='a rosbag2 bag folder (else: live topics)')
    parser.add_argument('--dashboard', action='store_true', help='the Fig 3.8 dashboard')
    parser.add_argument('-o', '--output', help='PNG file to write')
    parser.add_argument('--csv', help='also write the selected series to this CSV file')
    parser.add_argument('--list', action='store_true', help='list the numeric fields of a bag')
    parser.add_argument('--subplots', action='store_true', help='one axes per series')
    parser.add_argument('--robot', default='design', help='robot YAML (name or path)')
    parser.add_argument(
        '--namespace', default=None, help='namespace of the robot topics (default: detect)'
    )
    parser.add_argument('--supply-voltage', type=_positive, help='diamonds: supply V [V]')
    parser.add_argument('--time', choices=TIME_SOURCES, default='header', help='time stamps')
    parser.add_argument('--summary-json', help='dashboard: write its summary as JSON here')
    parser.add_argument(
        '--max-rate', type=_positive, help='bag: read at most N msgs/s per topic [Hz]'
    )
    parser.add_argument('--no-progress', action='store_true', help='no progress bar')
    parser.add_argument('--headless', action='store_true', help='live: no window, write -o')
    parser.add_argument('--duration', type=_positive, help='live: seconds to record')
    parser.add_argument('--timeout', type=_positive, default=5.0, help='live: topic wait [s]')
    parser.add_argument(
        '--use-sim-time', action='store_true', help='live: stamp header-less samples with /clock'
    )


def run(args: argparse.Namespace) -> int:
    """Dispatch: bag dashboard, bag list, bag series, or live."""
    from jimi_bringup.plotting.bagread import read_series
    from jimi_bringup.plotting.csvio import write_csv
    from jimi_bringup.plotting.render import render_series

    if args.bag is None:
        if args.dashboard or args.list:
            raise PlotError('--dashboard and --list need --bag BAG')
        return _live(args)
    progress = False if args.no_progress else None
    if args.list:
        return _list(args.bag)
    if args.dashboard:
        return _dashboard(args, progress)
    if not args.output and not args.csv:
        raise PlotError('nothing to write: give -o FILE.png and/or --csv FILE.csv')
    series = read_series(
        args.bag, args.series, time_source=args.time, progress=progress, max_rate=args.max_rate
    )
    if args.csv:
        rows = write_csv(series, args.csv)
        print(f'wrote {args.csv} ({rows} rows, {len(series)} series)')
    if args.output:
        render_series(series, args.output, subplots=args.subplots, title=str(args.bag))
        print(f'wrote {args.output}')
    return 0


def _list(bag_path: str) -> int:
    from jimi_bringup.plotting.bagread import open_bag

    with open_bag(bag_path) as bag:
        for topic, info in sorted(bag.topics.items()):
            print(f'{topic} [{info.msgtype}] {info.count} msgs')
            for name in bag.numeric_fields(topic):
                print(f'  {topic.lstrip("/")}/{name}')
    return 0


def _dashboard(args: argparse.Namespace, progress: bool | None) -> int:
    from jimi_bringup.plotting.dashboard import dashboard_data
    from jimi_bringup.plotting.render import render_dashboard

    if not args.output:
        raise PlotError('--dashboard needs -o FILE.png')
    if args.series:
        raise PlotError('--dashboard takes no topic/field arguments (use one or the other)')
    try:
        dash = dashboard_data(
            args.bag,
            args.robot,
            namespace=args.namespace,
            time_source=args.time,
            supply_voltage=args.supply_voltage,
            progress=progress,
            max_rate=args.max_rate,
        )
    except ValueError as exc:  # a robot description that lacks an actuator, bad parameters
        raise PlotError(str(exc)) from None
    render_dashboard(dash, args.output)
    if args.csv:
        from jimi_bringup.plotting.csvio import write_csv

        series = dash.time_series()
        rows = write_csv(series, args.csv)
        print(f'wrote {args.csv} ({rows} rows, {len(series)} dashboard series)')
    summary = dash.summary()
    if args.summary_json:
        Path(args.summary_json).write_text(json.dumps(summary, indent=2) + '\n')
    print(f'wrote {args.output}: {summary["panels"]} panels')
    for key, missing in summary['empty_panels'].items():
        print(f'  empty panel {key}: no data: {", ".join(missing)}')
    if summary['missing_topics']:
        print(f'  missing topics: {", ".join(summary["missing_topics"])}')
    stats = summary['stats']
    shares = [
        f'{name} {stats[f"{name}.{kind}_diamond_inside"]:.0%} ({kind[:3]})'
        for name in ('knee', 'hip')
        for kind in ('velocity', 'acceleration')
        if stats.get(f'{name}.{kind}_diamond_inside') is not None
    ]
    if shares:
        print(f'  samples inside the motor diamonds: {", ".join(shares)}')
    for name in ('knee', 'hip'):
        over = summary['stats'].get(f'{name}.bus_over_limit_samples')
        if over:
            peak = summary['stats'][f'{name}.bus_voltage_max_V']
            print(
                f'  warning: {name} bus above its board limit in {over:.0f} samples '
                f'(peak {peak:.1f} V; regeneration, thesis 4.6.4)',
                file=sys.stderr,
            )
    mismatch = summary['stats'].get('sim.link_energy_mismatch_J')
    if mismatch is not None and mismatch > MISMATCH_WARN_J:
        print(
            f"  warning: link energies differ from the simulator's by up to {mismatch:.2f} J: "
            f"is --robot {args.robot} the simulated robot (see the simulator's robot parameter)?",
            file=sys.stderr,
        )
    bad = {t: n for t, n in summary['undecodable'].items() if n}
    if bad:
        print(f'  undecodable messages (skipped): {bad}', file=sys.stderr)
    return 0


_NON_INTERACTIVE = ('agg', 'cairo', 'pdf', 'pgf', 'ps', 'svg', 'template')


def _window_possible() -> bool:
    """A display exists and matplotlib found a GUI backend for it (else: headless)."""
    if not (os.environ.get('DISPLAY') or os.environ.get('WAYLAND_DISPLAY')):
        return False
    import matplotlib

    return matplotlib.get_backend().lower() not in _NON_INTERACTIVE


def _live_selectors(node: Any, texts: list[str], timeout: float) -> list[tuple[Selector, Any]]:
    """Resolve each topic/field against the graph (waiting up to ``timeout`` s for topics)."""
    from jimi_bringup.bag.typestore import ensure_type, workspace_typestore
    from jimi_bringup.cli.graph import topic_types, wait_for_topic

    store = workspace_typestore()
    deadline = time.monotonic() + timeout
    resolved: list[tuple[Selector, Any]] = []
    for text in texts:
        while True:
            try:
                selector = split_selector(text, topic_types(node))
                break
            except UnknownSeriesError:
                if time.monotonic() >= deadline:
                    raise
                time.sleep(0.1)
        type_name = wait_for_topic(node, selector.topic, max(0.1, deadline - time.monotonic()))
        ensure_type(store, type_name)
        check_field(selector, type_name, store.fielddefs)
        if all(selector != sel for sel, _ in resolved):  # a series named twice is drawn once
            resolved.append((selector, conv.resolve_type(type_name)))
    return resolved


def _live(args: argparse.Namespace) -> int:
    from rclpy.parameter import Parameter

    from jimi_bringup.cli.graph import cli_node, qos_for
    from jimi_bringup.plotting.live import LiveBuffer

    if not args.series:
        raise NothingToPlotError('nothing to plot: name some topic/field (or use --bag BAG)')
    headless = args.headless or not _window_possible()
    if headless and not (args.output or args.csv):
        raise PlotError(
            'live plot without a window (no display or no GUI backend) needs -o FILE.png '
            '(and/or --csv FILE)'
        )
    duration = args.duration if args.duration is not None else (10.0 if headless else None)
    with cli_node('jimi_plot') as node:
        if args.use_sim_time:
            node.set_parameters([Parameter('use_sim_time', Parameter.Type.BOOL, True)])
        resolved = _live_selectors(node, args.series, args.timeout)
        buffer = LiveBuffer([sel.name for sel, _ in resolved])
        clock = node.get_clock()
        by_topic: dict[str, list[Selector]] = {}
        for sel, _ in resolved:
            by_topic.setdefault(sel.topic, []).append(sel)

        def callback_for(selectors: list[Selector]) -> Any:
            def on_message(msg: Any) -> None:
                stamp = message_stamp_ns(msg) or clock.now().nanoseconds
                for sel in selectors:
                    try:
                        value = conv.get_field(msg, sel.field)
                    except MessageFieldError:  # e.g. this message's sequence is shorter
                        value = None
                    buffer.add(sel.name, stamp, value)

            return on_message

        types = {sel.topic: cls for sel, cls in resolved}
        subs = [
            node.create_subscription(types[t], t, callback_for(s), qos_for(node, t))
            for t, s in by_topic.items()
        ]
        try:
            if headless:
                assert duration is not None
                time.sleep(duration)
            else:
                _window(buffer, duration)
        finally:
            for sub in subs:
                node.destroy_subscription(sub)
    return _write_live(args, buffer)


def _window(buffer: Any, duration: float | None) -> None:
    import matplotlib.pyplot as plt

    plt.ion()
    fig, ax = plt.subplots()
    lines = {name: ax.plot([], [], label=name)[0] for name in buffer.names}
    ax.legend(fontsize=7)
    ax.set_xlabel('t [s]')
    start = time.monotonic()
    while plt.fignum_exists(fig.number) and (
        duration is None or time.monotonic() - start < duration
    ):
        for s in buffer.series():
            lines[s.name].set_data(s.t, s.values)
        ax.relim()
        ax.autoscale_view()
        plt.pause(0.2)


def _write_live(args: argparse.Namespace, buffer: Any) -> int:
    from jimi_bringup.plotting.csvio import write_csv
    from jimi_bringup.plotting.render import series_figure

    series = buffer.series()
    counts = ', '.join(f'{s.name}: {len(s)}' for s in series)
    if not any(len(s) for s in series):
        raise NothingToPlotError(f'no samples received ({counts})')
    skipped = {n: c for n, c in buffer.not_numeric.items() if c}
    if skipped:
        print(f'samples without a numeric value (skipped): {skipped}', file=sys.stderr)
    if args.csv:
        write_csv(series, args.csv)
        print(f'wrote {args.csv}')
    if args.output:
        series_figure(series, subplots=args.subplots, title='live').savefig(args.output)
        print(f'wrote {args.output} ({counts})')
    return 0
