"""The shared I/O loop: handlers on one thread, periodic duties, a failing handler removed."""

import itertools
import socket
import threading
import time

from jimi_common.io_loop import IoLoop


def _wait(predicate, timeout=5.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end and not predicate():
        time.sleep(0.005)
    return predicate()


def _bound_pair():
    """Two non-blocking UDP sockets on free localhost ports."""
    pair = []
    for _ in range(2):
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.bind(('127.0.0.1', 0))
        sock.setblocking(False)
        pair.append(sock)
    return pair


def test_readers_and_periodic_duties_run_on_the_loops_one_thread():
    loop = IoLoop('test-loop')
    a, b = _bound_pair()
    got, threads, ticks = [], set(), []

    def reader(sock):
        def handle():
            threads.add(threading.current_thread().name)
            got.append((sock is a, sock.recv(100)))

        return handle

    loop.add_reader(a, reader(a))
    loop.add_reader(b, reader(b))
    duty = loop.add_periodic(0.01, ticks.append)
    try:
        sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        for k in range(5):
            sender.sendto(b'a%d' % k, a.getsockname())
            sender.sendto(b'b%d' % k, b.getsockname())
        assert _wait(lambda: len(got) == 10 and len(ticks) >= 5)
        assert [m for first, m in got if first] == [b'a%d' % k for k in range(5)]
        assert threads == {'test-loop'}
        assert all(t2 > t1 for t1, t2 in itertools.pairwise(ticks))
        loop.remove_periodic(duty)
        n = len(ticks)
        time.sleep(0.05)
        assert len(ticks) <= n + 1  # stopped
    finally:
        loop.stop()
        for s in (a, b):
            s.close()


def test_a_raising_handler_is_removed_and_reported_the_others_go_on():
    loop = IoLoop('test-loop-errors')
    bad, good = _bound_pair()
    errors, good_got = [], []

    def broken():
        bad.recv(100)
        raise RuntimeError('handler bug')

    loop.add_reader(bad, broken, errors.append)
    loop.add_reader(good, lambda: good_got.append(good.recv(100)))
    try:
        sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sender.sendto(b'x', bad.getsockname())
        assert _wait(lambda: len(errors) == 1)
        assert isinstance(errors[0], RuntimeError) and 'handler bug' in loop.errors[0]
        sender.sendto(b'y', bad.getsockname())  # no longer served
        sender.sendto(b'z', good.getsockname())
        assert _wait(lambda: good_got == [b'z'])
        time.sleep(0.05)
        assert len(errors) == 1
    finally:
        loop.stop()
        for s in (bad, good):
            s.close()


def test_background_work_runs_between_socket_passes_a_reader_waits_one_unit_at_most():
    loop = IoLoop('test-loop-background')
    sock, _ = _bound_pair()
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    log, left = [], [3]

    def unit():  # one heavy callback; the first one sees a datagram arrive meanwhile
        log.append('unit')
        if len(log) == 1:
            sender.sendto(b'x', sock.getsockname())
            time.sleep(0.01)
        left[0] -= 1
        return left[0] > 0

    loop.set_background(unit)
    loop.add_reader(sock, lambda: log.append(sock.recv(100)))
    try:
        loop.wake()  # from this (another) thread
        assert _wait(lambda: left[0] == 0)
        assert log == ['unit', b'x', 'unit', 'unit']  # the reader between two units
        loop.wake()  # woken again later: runs again (returns False: done)
        assert _wait(lambda: log.count('unit') == 4)
    finally:
        loop.stop()
        sock.close()
        sender.close()
