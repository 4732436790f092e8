"""What the parts of a `DriverCore` share: the links, the settings, the lock, the socket.

Sessions, command arbitration and routines each hold the one `CoreState` of their core, so a
replaced `settings` reaches all of them at once, and every `BoardLink` change that must not
interleave with the I/O thread's is made under the same `lock`.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
import threading

from jimi_driver.board_io import BoardSocket
from jimi_driver.board_link import BoardLink
from jimi_driver.settings import DriverSettings


@dataclass(slots=True, eq=False)
class CoreState:
    """The shared state of one driver core."""

    links: dict[str, BoardLink]  # name -> the board's runtime state
    settings: DriverSettings
    lock: threading.RLock  # serializes decisions, sends and link updates across threads
    sock: BoardSocket
    unknown_senders: Counter[str]  # datagrams and commands of no known board, by cause
    decode_errors: Counter[str]  # from senders not yet bound to a board
