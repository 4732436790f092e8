"""``jimi demo [-o DIR]``: the pre-hopping demo (talker + listener over DDS, recorded).

Starts ``listener`` and ``talker`` (jimi_bringup demo_nodes) as separate processes through
``jimi run``, records ``demo/actuator_state`` and ``diagnostics`` with the BagRecorder, waits
until the talker has sent its ``count`` messages, stops everything and prints messages
sent / received / recorded and the bag path. Exit 0 when all three agree and the listener saw
no inconsistent message. (The bringup issue replaces this with the hopping demo.)
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from datetime import datetime
import os
from pathlib import Path
import signal
import subprocess
import sys
import time
from typing import Any

from rosbags.rosbag2 import Reader

from jimi_bringup.bag.recorder import BagRecorder
from jimi_bringup.bag.typestore import workspace_typestore
from jimi_bringup.cli.errors import CliError

HELP = 'Run the demo: talker + listener exchanging jimi_msgs while a bag is recorded.'
TOPIC = '/demo/actuator_state'


@dataclass
class DemoResult:
    """Counts of one demo run."""

    bag: Path
    sent: int
    received: int
    recorded: int
    inconsistent: int
    gaps: int

    @property
    def ok(self) -> bool:
        """Every message sent was received and recorded, and all were consistent."""
        return self.sent == self.received == self.recorded > 0 and not self.inconsistent


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``jimi demo``."""
    parser.add_argument('-o', '--output', default='', help='bag folder (default runs/demo_<time>)')
    parser.add_argument('--duration', type=float, default=4.0, help='talking time [s]')
    parser.add_argument('--rate', type=float, default=50.0, help='talker rate [Hz]')


def _start(executable: str, params: list[str], log: Path) -> subprocess.Popen[bytes]:
    cmd = [sys.executable, '-m', 'jimi_bringup.cli.main', 'run', 'jimi_bringup', executable]
    if params:
        cmd += ['--ros-args', *(a for p in params for a in ('-p', p))]
    with log.open('wb') as out:
        return subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, env=dict(os.environ))


def _stop(proc: subprocess.Popen[bytes]) -> None:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=10.0)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def _last_diagnostics(bag: Path) -> dict[str, dict[str, str]]:
    """Node name -> the key/values of its last diagnostics status in the bag."""
    store = workspace_typestore()
    last: dict[str, dict[str, str]] = {}
    with Reader(bag) as reader:
        conns = [c for c in reader.connections if c.topic == '/diagnostics']
        for conn, _stamp, data in reader.messages(connections=conns):
            msg: Any = store.deserialize_cdr(data, conn.msgtype)
            for status in msg.status:
                last[status.name] = {kv.key: kv.value for kv in status.values}
    return last


def run_demo(output: Path, duration: float, rate: float) -> DemoResult:
    """Run the demo once and return its counts (the library form of ``jimi demo``)."""
    if not 0.5 <= duration <= 600.0:
        raise CliError(f'--duration {duration} s is outside [0.5, 600]')
    if not 1.0 <= rate <= 1000.0:
        raise CliError(f'--rate {rate} Hz is outside [1, 1000]')
    count = round(duration * rate)
    logs = output.parent / f'{output.name}_logs'
    recorder = BagRecorder(output, [TOPIC, '/diagnostics'])
    logs.mkdir(parents=True, exist_ok=True)
    recorder.start()
    listener = _start('listener', [], logs / 'listener.log')
    talker = None
    try:
        params = [f'rate:={rate}', f'count:={count}', 'wait_subscribers:=2']
        # the talker starts counting once the listener and the recorder are matched
        talker = _start('talker', params, logs / 'talker.log')
        deadline = time.monotonic() + duration + 20.0
        rec = recorder.summary.topics
        while time.monotonic() < deadline and talker.poll() is None:
            if TOPIC in rec and rec[TOPIC].written >= count:
                break
            time.sleep(0.1)
        time.sleep(2.5)  # the 1 Hz diagnostics of both nodes report the final counts
    finally:
        for proc in (talker, listener):
            if proc is not None:
                _stop(proc)
        summary = recorder.stop()
    diag = _last_diagnostics(output)
    talk, listen = diag.get('/talker', {}), diag.get('/listener', {})
    return DemoResult(
        bag=output,
        sent=int(talk.get('sent', 0)),
        received=int(listen.get('received', 0)),
        recorded=summary.topics[TOPIC].written if TOPIC in summary.topics else 0,
        inconsistent=int(listen.get('inconsistent', 0)),
        gaps=int(listen.get('gaps', 0)),
    )


def run(args: argparse.Namespace) -> int:
    """Run the demo and print its summary."""
    output = Path(args.output or f'runs/demo_{datetime.now():%Y%m%d_%H%M%S}')
    print(
        f'demo: talker -> listener on {TOPIC} for {args.duration:g} s at {args.rate:g} Hz',
        flush=True,
    )
    result = run_demo(output, args.duration, args.rate)
    print(
        f'demo: sent {result.sent}, received {result.received}, recorded {result.recorded} '
        f'(gaps {result.gaps}, inconsistent {result.inconsistent})\n'
        f'demo: bag {result.bag} (jimi bag info {result.bag}); logs {result.bag}_logs/',
        flush=True,
    )
    if not result.ok:
        print('demo: FAILED: the counts disagree (see the logs)', file=sys.stderr)
        return 1
    print('demo: OK', flush=True)
    return 0
