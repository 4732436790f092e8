"""Bag series: selectors, values, times, CSV round trip, and the error contracts."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer

from jimi_bringup.bag.typestore import workspace_typestore
from jimi_bringup.plotting.bagread import open_bag, read_series
from jimi_bringup.plotting.csvio import read_csv, write_csv
from jimi_bringup.plotting.errors import (
    CsvFormatError,
    NotABagError,
    NothingToPlotError,
    UnknownSeriesError,
)
from jimi_bringup.plotting.live import LiveBuffer
from jimi_bringup.plotting.physics import derivative
from jimi_bringup.plotting.series import Series, field_extractor, numeric_fields, split_selector
from jimi_bringup.plotting.synthetic import Signals, default_message, write_synthetic_bag

TOPICS = ['/robot_state', '/actuators/knee/state', '/actuators/knee/estimate']


@pytest.fixture(scope='module')
def bag(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Signals]:
    path = tmp_path_factory.mktemp('series') / 'bag'
    return path, write_synthetic_bag(path, duration=0.5)


def test_selector_splits_against_the_longest_topic() -> None:
    sel = split_selector('actuators/knee/state/rotor_angle', TOPICS)
    assert (sel.topic, sel.field) == ('/actuators/knee/state', 'rotor_angle')
    sel = split_selector('/actuators/knee/estimate/effort[2]', TOPICS)
    assert (sel.topic, sel.field, sel.name) == (
        '/actuators/knee/estimate',
        'effort.2',
        'actuators/knee/estimate/effort.2',
    )


def test_selector_errors_name_close_topics() -> None:
    with pytest.raises(UnknownSeriesError, match=r'did you mean: /robot_state'):
        split_selector('robot_stat/knee_angle', TOPICS)
    with pytest.raises(UnknownSeriesError, match='names a topic but no field'):
        split_selector('robot_state', TOPICS)


def test_numeric_fields_expand_arrays_and_skip_strings() -> None:
    defs = workspace_typestore().fielddefs
    fields = numeric_fields('jimi_msgs/msg/HypoSeaEstimate', defs)
    assert {'effort.0', 'effort.3', 'state_covariance.15', 'parameters.<i>'} <= set(fields)
    assert 'header.stamp.sec' in fields
    assert 'name' not in fields and 'header.frame_id' not in fields and 'effort.4' not in fields


def test_read_series_values_and_times(bag: tuple[Path, Signals]) -> None:
    path, sig = bag
    knee, rotor, cmd, sec = read_series(
        path,
        [
            'robot_state/knee_angle',
            'actuators/knee/state/rotor_angle',
            'joint_torque_command/torque[1]',
            'robot_state/header.stamp.sec',
        ],
    )
    assert len(knee) == 100 and len(rotor) == 200 and len(cmd) == 50
    np.testing.assert_allclose(np.diff(knee.t), 1 / 200.0, atol=1e-9)
    assert min(knee.t[0], rotor.t[0], cmd.t[0]) == 0.0
    np.testing.assert_allclose(knee.values, sig.joint('knee', knee.t)[0], atol=1e-12)
    p = sig.command('knee', cmd.t)  # torque[1] is the knee (names: hip, knee)
    np.testing.assert_allclose(cmd.values, p, atol=1e-9)
    assert set(sec.values) == {1000.0}  # start_ns = 1000 s


def test_a_series_named_twice_is_read_once(bag: tuple[Path, Signals]) -> None:
    series = read_series(bag[0], ['robot_state/knee_angle', '/robot_state/knee_angle'])
    assert [s.name for s in series] == ['robot_state/knee_angle']


def test_log_time_source_uses_receive_times(tmp_path: Path) -> None:
    path = tmp_path / 'bag'
    write_synthetic_bag(path, duration=0.2, topics=['robot_state'])
    header = read_series(path, ['robot_state/foot_x'])[0]
    log = read_series(path, ['robot_state/foot_x'], time_source='log')[0]
    np.testing.assert_allclose(header.t, log.t)  # the synthetic bag logs at the stamp


def test_unknown_field_lists_close_matches(bag: tuple[Path, Signals]) -> None:
    with pytest.raises(UnknownSeriesError, match=r'no numeric field .knee_angl.*knee_angle'):
        read_series(bag[0], ['robot_state/knee_angl'])
    with pytest.raises(UnknownSeriesError, match=r'no numeric field .name'):
        read_series(bag[0], ['actuators/knee/state/name'])  # a string does not plot
    with pytest.raises(UnknownSeriesError, match=r'no topic for .vicon/body/pose'):
        read_series(bag[0], ['vicon/body/pose/pose.position.x'])
    with pytest.raises(NothingToPlotError, match='no series selected'):
        read_series(bag[0], [])


def test_not_a_bag_errors(tmp_path: Path) -> None:
    with pytest.raises(NotABagError, match='no such file'):
        read_series(tmp_path / 'nope', ['robot_state/knee_angle'])
    (tmp_path / 'empty').mkdir()
    with pytest.raises(NotABagError, match='not a rosbag2 bag'):
        read_series(tmp_path / 'empty', ['robot_state/knee_angle'])
    (tmp_path / 'file.mcap').write_bytes(b'not mcap')
    with pytest.raises(NotABagError, match='not a rosbag2 bag'):
        read_series(tmp_path / 'file.mcap', ['robot_state/knee_angle'])
    broken = tmp_path / 'broken'
    broken.mkdir()
    (broken / 'metadata.yaml').write_text('rosbag2_bagfile_information: {version: 9}\n')
    with pytest.raises(NotABagError, match='cannot open the bag'):
        read_series(broken, ['robot_state/knee_angle'])


def test_undecodable_messages_are_counted_not_hidden(tmp_path: Path) -> None:
    store = workspace_typestore()
    msgtype = 'jimi_msgs/msg/RobotState'
    writer = Writer(tmp_path / 'bag', version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    conn = writer.add_connection('/robot_state', msgtype, typestore=store)
    for i in range(3):
        msg = default_message(store, msgtype, knee_angle=float(i))
        writer.write(conn, 10 + i, store.serialize_cdr(msg, msgtype))
    writer.write(conn, 20, b'\x00\x01\x00\x00\x05')  # truncated CDR
    writer.close()
    with open_bag(tmp_path / 'bag') as bag:
        tables = bag.read({'robot_state': {'knee_angle': field_extractor('knee_angle')}})
    table = tables['/robot_state']
    assert table.undecodable == 1
    assert table.columns['knee_angle'].tolist() == [0.0, 1.0, 2.0]
    assert table.time_source == 'log'  # unset header stamps fall back to receive times


def test_csv_round_trip_with_different_time_bases(
    bag: tuple[Path, Signals], tmp_path: Path
) -> None:
    series = read_series(
        bag[0], ['robot_state/knee_angle', 'robot_state/hip_angle', 'controller/status/sigma']
    )
    out = tmp_path / 'out.csv'
    rows = write_csv(series, out)
    assert rows == len(np.unique(np.concatenate([s.t for s in series])))
    back = read_csv(out)
    assert [s.name for s in back] == [s.name for s in series]
    for a, b in zip(series, back, strict=True):
        np.testing.assert_array_equal(a.t, b.t)
        np.testing.assert_array_equal(a.values, b.values)  # repr: exact float64


def test_csv_keeps_nan_and_repeated_stamps(tmp_path: Path) -> None:
    s = Series('a/x', np.array([0.0, 0.5, 0.5, 1.0]), np.array([1.0, np.nan, 3.0, -2.5e-300]))
    other = Series('b/y', np.array([0.5]), np.array([7.0]))
    write_csv([s, other], tmp_path / 'x.csv')
    a, b = read_csv(tmp_path / 'x.csv')
    np.testing.assert_array_equal(a.t, s.t)
    np.testing.assert_array_equal(a.values, s.values)  # NaN == NaN for array_equal
    assert b.t.tolist() == [0.5] and b.values.tolist() == [7.0]


def test_csv_errors(tmp_path: Path) -> None:
    with pytest.raises(NothingToPlotError):
        write_csv([], tmp_path / 'x.csv')
    bad = tmp_path / 'bad.csv'
    bad.write_text('t,a\n0,1\n')
    with pytest.raises(CsvFormatError, match="first column must be 'time'"):
        read_csv(bad)
    bad.write_text('time,a\n0,1,2\n')
    with pytest.raises(CsvFormatError, match=':2: 3 cells'):
        read_csv(bad)
    bad.write_text('time,a\n0,x\n')
    with pytest.raises(CsvFormatError, match='not a number'):
        read_csv(bad)


def test_derivative_is_exact_on_quadratics_with_irregular_steps() -> None:
    rng = np.random.default_rng(7)
    t = np.cumsum(rng.uniform(0.5e-3, 2e-3, size=200))
    y = 3.0 * t**2 - t
    d = derivative(y, t)
    np.testing.assert_allclose(d[1:-1], 6.0 * t[1:-1] - 1.0, rtol=1e-9, atol=1e-9)
    # a repeated stamp (lost-packet duplicate) does not divide by zero
    t2 = np.array([0.0, 0.1, 0.1, 0.2])
    assert np.all(np.isfinite(derivative(np.array([0.0, 1.0, 1.0, 2.0]), t2)))


def test_live_buffer_counts_what_it_cannot_plot() -> None:
    buf = LiveBuffer(['a', 'b'], capacity=3)
    for i in range(5):
        buf.add('a', 1_000 + i * 10**8, i * 0.5)
    buf.add('b', 1_500, 'text')
    buf.add('b', 1_600, float('inf'))
    buf.add('b', 1_700, True)
    a, b = buf.series()
    assert a.values.tolist() == [1.0, 1.5, 2.0]  # newest 3 kept
    assert buf.overflowed == {'a': 2, 'b': 0}
    assert buf.not_numeric == {'a': 0, 'b': 2}
    assert b.values.tolist() == [1.0]
    assert a.t[0] == pytest.approx((2 * 10**8 - 700) * 1e-9)  # t0 = earliest buffered sample
    with pytest.raises(ValueError, match='capacity'):
        LiveBuffer(['a'], capacity=0)


def test_progress_bar_reports_messages_read(
    bag: tuple[Path, Signals], capsys: pytest.CaptureFixture[str]
) -> None:
    read_series(bag[0], ['robot_state/knee_angle'], progress=True)
    err = capsys.readouterr().err
    assert 'reading bag' in err and '/100 [' in err  # total: robot_state's 100 messages
    read_series(bag[0], ['robot_state/knee_angle'], progress=False)
    assert capsys.readouterr().err == ''
