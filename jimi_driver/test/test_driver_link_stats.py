"""Sequence classification (gaps, duplicates, reordering, wrap, restart), rate, board clock."""

from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest

from jimi_driver.link_stats import Arrival, BoardClock, LatencyMeter, RateMeter, SequenceTracker


def classify_all(seqs):
    tracker = SequenceTracker()
    return tracker, [tracker.classify(s) for s in seqs]


def test_in_order_stream_has_no_loss():
    tracker, arrivals = classify_all(range(1, 1001))
    assert arrivals[0] is Arrival.FIRST and all(a is Arrival.NEXT for a in arrivals[1:])
    assert (tracker.accepted, tracker.lost, tracker.gaps, tracker.loss_fraction) == (1000, 0, 0, 0)


def test_gap_counts_missing_and_a_late_arrival_recovers_it():
    tracker, arrivals = classify_all([1, 2, 5, 3, 6])
    assert arrivals[2] is Arrival.AFTER_GAP and arrivals[3] is Arrival.LATE
    assert (tracker.lost, tracker.gaps, tracker.reordered, tracker.accepted) == (1, 1, 1, 4)
    assert tracker.loss_fraction == pytest.approx(1 / 5)


def test_duplicates_are_never_published():
    tracker, arrivals = classify_all([1, 2, 2, 3, 1, 3])
    assert [a.publish for a in arrivals] == [True, True, False, True, False, False]
    assert tracker.duplicates == 3


def test_wrap_around_2_32_is_in_order():
    tracker, arrivals = classify_all([0xFFFFFFFE, 0xFFFFFFFF, 0, 1])
    assert [a for a in arrivals[1:]] == [Arrival.NEXT] * 3 and tracker.lost == 0


def test_a_big_jump_back_is_a_board_restart():
    tracker, arrivals = classify_all([100_000, 100_001, 1, 2])
    assert arrivals[2] is Arrival.RESTART and arrivals[3] is Arrival.NEXT
    assert tracker.restarts == 1


@settings(max_examples=300, deadline=None)
@given(st.permutations(list(range(2, 60))), st.sets(st.integers(2, 59), max_size=20))
def test_any_shuffle_with_drops_accounts_for_every_packet(order, dropped):
    # A session starts at sequence 1; the rest arrive in any order, some never. Invariants:
    # each received sequence is published or recovered-late exactly once, never twice, and
    # `lost` is exactly the sequences below the newest one that never arrived.
    received = [1] + [s for s in order if s not in dropped]
    tracker, arrivals = classify_all(received)
    published = [s for s, a in zip(received, arrivals, strict=True) if a.publish]
    late = [s for s, a in zip(received, arrivals, strict=True) if a is Arrival.LATE]
    assert len(set(published)) == len(published)
    assert sorted(published + late) == sorted(received)
    assert tracker.duplicates == 0
    assert tracker.lost == sum(1 for s in dropped if s < max(received))
    assert published == sorted(published)  # the published stream never goes back in time


def test_rate_meter_counts_events_per_second():
    meter = RateMeter(window=1.0)
    for k in range(500):
        meter.tick(k * 0.002)
    assert meter.rate(0.998) == pytest.approx(500.0)
    assert meter.rate(3.0) == 0.0
    with pytest.raises(ValueError, match='must be > 0'):
        RateMeter(0.0)


def test_latency_percentiles():
    meter = LatencyMeter(size=100)
    for k in range(1, 201):
        meter.add(k * 1e-6)  # ring keeps 101..200 us
    p50, p99 = meter.percentiles(50, 99)
    assert p50 == pytest.approx(150.5e-6) and p99 == pytest.approx(199.01e-6)
    assert meter.maximum == pytest.approx(200e-6)


def test_board_clock_maps_to_the_fastest_transport():
    clock = BoardClock(drift=0.0)
    # board time 0..; host sees it 1000 s later plus 0.2..0.5 ms of jitter
    jitter = [0.0005, 0.0002, 0.0004, 0.0003]
    mapped = [clock.host_time(k * 0.001, 1000.0 + k * 0.001 + j) for k, j in enumerate(jitter)]
    assert mapped[-1] == pytest.approx(1000.0 + 0.003 + 0.0002)  # the 0.3 ms slewed off
    assert mapped[0] == pytest.approx(1000.0005)


def test_rate_can_be_read_while_another_thread_ticks():
    # diagnostics read the rate from the executor thread while the I/O thread ticks
    import threading

    meter = RateMeter(window=0.05)
    stop = threading.Event()

    def tick() -> None:
        t = 0.0
        while not stop.is_set():
            t += 1e-4
            meter.tick(t)

    thread = threading.Thread(target=tick)
    thread.start()
    try:
        for _ in range(2000):
            assert meter.rate(1e9) >= 0.0  # raised "deque mutated during iteration" before
    finally:
        stop.set()
        thread.join()


def test_board_clock_stays_increasing_when_the_transport_gets_faster():
    clock = BoardClock(drift=1e-4, slew=0.1)
    rng = np.random.default_rng(1)
    mapped, receipts = [], []
    for k in range(400):
        delay = 0.002 if k < 100 else 0.0003  # a loaded host, then a quiet one [s]
        receipt = 50.0 + k * 0.001 + delay + rng.uniform(0.0, 1e-4)
        mapped.append(clock.host_time(k * 0.001, receipt))
        receipts.append(receipt)
    steps = np.diff(mapped)
    assert steps.min() >= 0.0009 - 1e-12  # at most the 10 % slew, never backwards
    late = np.array(mapped) - np.array(receipts)
    assert late.max() <= 0.0017 + 1e-9  # the correction still to go, at most
    assert late[-100:].max() <= 0.0  # slewed in (17 ms): not later than receipt again
    assert mapped[-1] - 0.399 == pytest.approx(50.0003, abs=1e-4)  # converged to the new delay
