"""``jimi plot`` live and headless: a publisher of known values, the CSV and PNG it yields."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
import threading
import time

import numpy as np
import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import qos_profile_sensor_data

from jimi_bringup.bag.recorder import BagRecorder
from jimi_bringup.cli.main import main
from jimi_bringup.plotting.bagread import read_series
from jimi_bringup.plotting.csvio import read_csv
from jimi_bringup.plotting.dashboard import dashboard_data
from jimi_msgs.msg import RobotState

PERIOD = 0.02  # publish period [s]
STAMP_STEP_NS = 50_000_000  # header stamp step per message [ns]


@pytest.fixture
def publisher(ros_domain_id: int) -> Iterator[list[int]]:
    """RobotState k: knee_angle = 0.01 k, header stamp = 100 s + k * 50 ms (sensor QoS)."""
    context = Context()
    rclpy.init(context=context)
    node = rclpy.create_node('known_state', context=context)
    pub = node.create_publisher(RobotState, 'robot_state', qos_profile_sensor_data)
    sent: list[int] = []

    def tick() -> None:
        k = len(sent)
        msg = RobotState()
        stamp = 100 * 10**9 + k * STAMP_STEP_NS
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, 10**9)
        msg.knee_angle = 0.01 * k
        msg.contact = RobotState.CONTACT_STANCE
        pub.publish(msg)
        sent.append(k)

    node.create_timer(PERIOD, tick)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    thread = threading.Thread(target=executor.spin, daemon=True)
    thread.start()
    try:
        yield sent
    finally:
        executor.shutdown(timeout_sec=2.0)
        node.destroy_node()
        context.try_shutdown()
        thread.join(timeout=5.0)


def test_live_headless_plot_records_the_published_values(
    publisher: list[int], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.delenv('DISPLAY', raising=False)  # no display: headless even without the flag
    png, csv = tmp_path / 'live.png', tmp_path / 'live.csv'
    code = main(
        ['plot', 'robot_state/knee_angle', 'robot_state/contact', '/robot_state/contact',
         '-o', str(png),
         '--csv', str(csv), '--duration', '3', '--timeout', '20']
    )  # fmt: skip
    assert code == 0
    assert png.read_bytes()[:4] == b'\x89PNG'
    knee, contact = read_csv(csv)
    assert len(knee) >= 5  # ~150 sent in 3 s; a loaded machine still delivers some
    assert len(knee) <= len(publisher)
    index = np.round(knee.values / 0.01)
    np.testing.assert_allclose(knee.values, 0.01 * index, atol=1e-12)  # only sent values
    # Times come from the header stamps: t = (k - k0) * 50 ms, exactly as published.
    np.testing.assert_allclose(knee.t, (index - index[0]) * STAMP_STEP_NS * 1e-9, atol=1e-9)
    assert np.all(np.diff(index) > 0)
    assert set(contact.values) == {float(RobotState.CONTACT_STANCE)}


def test_live_unknown_field_and_topic_fail_clearly(
    publisher: list[int], capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    out = str(tmp_path / 'x.png')
    assert (
        main(['plot', 'robot_state/knee_angel', '--headless', '-o', out, '--timeout', '20']) != 0
    )
    assert 'did you mean: robot_state/knee_angle' in capsys.readouterr().err
    code = main(['plot', 'no_such_topic/x', '--headless', '-o', out, '--timeout', '0.5'])
    assert code != 0
    assert 'no topic for' in capsys.readouterr().err


def test_live_needs_an_output_without_a_window(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.delenv('DISPLAY', raising=False)
    monkeypatch.delenv('WAYLAND_DISPLAY', raising=False)
    assert main(['plot', 'robot_state/knee_angle']) != 0
    assert 'needs -o FILE.png' in capsys.readouterr().err
    assert main(['plot']) != 0
    assert 'nothing to plot' in capsys.readouterr().err


@pytest.mark.e2e
def test_a_bag_recorded_from_live_traffic_plots(publisher: list[int], tmp_path: Path) -> None:
    """The recorder's MCAP (embedded definitions, sensor QoS) reads back into every panel."""
    recorder = BagRecorder(tmp_path / 'bag', ['robot_state'])
    recorder.start()
    deadline = time.monotonic() + 30.0
    while recorder.summary.written < 20 and time.monotonic() < deadline:
        time.sleep(0.1)
    recorder.stop()
    (knee,) = read_series(tmp_path / 'bag', ['robot_state/knee_angle'])
    assert len(knee) >= 20
    index = np.round(knee.values / 0.01)
    np.testing.assert_allclose(knee.t, (index - index[0]) * STAMP_STEP_NS * 1e-9, atol=1e-9)
    dash = dashboard_data(tmp_path / 'bag')
    assert dash.time_source['robot_state'] == 'header'
    np.testing.assert_array_equal(dash.panel('joint_angles').trace('theta_k').y, knee.values)
    assert 'actuators/knee/state' in dash.summary()['empty_panels']['rotor_angles']


def test_live_window_loop_updates_and_then_writes(
    publisher: list[int], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The window path (pyplot loop), run on the Agg backend as if a display existed."""
    import matplotlib
    import matplotlib.pyplot as plt

    from jimi_bringup.cli import verb_plot

    matplotlib.use('Agg', force=True)
    monkeypatch.setattr(verb_plot, '_window_possible', lambda: True)
    csv = tmp_path / 'w.csv'
    code = main(
        ['plot', 'robot_state/knee_angle', '--duration', '2', '--csv', str(csv),
         '--timeout', '20']
    )  # fmt: skip
    assert code == 0
    fig = plt.gcf()
    (line,) = fig.axes[0].get_lines()
    assert line.get_label() == 'robot_state/knee_angle' and len(line.get_xdata()) > 0
    (knee,) = read_csv(csv)
    assert len(knee) >= len(line.get_xdata())  # the CSV holds at least what was drawn
    plt.close('all')
