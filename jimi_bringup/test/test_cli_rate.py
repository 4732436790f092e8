"""RateMeter statistics of `jimi topic hz` against numpy (pure)."""

import numpy as np
import pytest

from jimi_bringup.cli.rate import RateMeter


def test_rate_and_period_statistics_match_numpy() -> None:
    rng = np.random.default_rng(3)
    periods = 0.01 + rng.uniform(-0.002, 0.002, 200)  # 100 Hz with jitter [s]
    times = np.concatenate([[5.0], 5.0 + np.cumsum(periods)])
    meter = RateMeter(window=10000)
    for t in times:
        meter.add(float(t))
    report = meter.report()
    assert report is not None
    assert report.rate == pytest.approx(1.0 / periods.mean(), rel=1e-9)
    assert report.min_period == pytest.approx(periods.min())
    assert report.max_period == pytest.approx(periods.max())
    assert report.std_period == pytest.approx(periods.std(), rel=1e-6)
    assert report.window == 200 and meter.count == 201


def test_window_keeps_only_the_last_periods() -> None:
    meter = RateMeter(window=5)
    t = 0.0
    for _ in range(20):  # 10 Hz
        t += 0.1
        meter.add(t)
    for _ in range(5):  # then 50 Hz
        t += 0.02
        meter.add(t)
    report = meter.report()
    assert report is not None and report.window == 5
    assert report.rate == pytest.approx(50.0)
    assert report.std_period == pytest.approx(0.0, abs=1e-12)


def test_no_report_before_two_messages_and_clock_jumps_are_counted() -> None:
    meter = RateMeter(window=10)
    assert meter.report() is None
    meter.add(1.0)
    assert meter.report() is None
    meter.add(0.5)  # clock jumped back (e.g. sim time reset)
    assert meter.out_of_order == 1 and meter.report() is None
    meter.add(0.75)
    report = meter.report()
    assert report is not None and report.rate == pytest.approx(4.0)
    assert 'average rate: 4.000' in report.format()


def test_window_must_be_positive() -> None:
    with pytest.raises(ValueError, match='window = 0 must be >= 1'):
        RateMeter(window=0)
