"""Taking what queued on a UDP socket while the host was behind.

The driver and the Vicon bridge both read a datagram and then every one queued behind it (up
to a bound), so that they act on the newest instead of working through a backlog.
"""

from __future__ import annotations

import select
import socket
import time
from typing import Any

Datagram = tuple[bytes, Any, float]  # (data, sender address, time.monotonic() at receipt [s])


def take_queued(sock: socket.socket, first: Datagram, limit: int, size: int) -> list[Datagram]:
    """`first` and the datagrams already queued behind it, oldest first, at most `limit`.

    select, not MSG_DONTWAIT: a socket with a timeout waits that long even then.
    """
    arrived = [first]
    while len(arrived) < limit and select.select([sock], [], [], 0.0)[0]:
        try:
            data, sender = sock.recvfrom(size)
        except OSError:  # emptied meanwhile, or an ICMP error: what was taken stands
            break
        arrived.append((data, sender, time.monotonic()))
    return arrived
