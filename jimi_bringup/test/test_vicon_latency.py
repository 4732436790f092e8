"""`jimi vicon latency`: the latency found in a bag whose Vicon stamps are known to be late,
written where the bridge reads it, and the error contracts (missing topics, wrong sign, no
bridge diagnostics)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer

from jimi_bringup.bag.typestore import workspace_typestore
from jimi_bringup.cli import main
from jimi_bringup.plotting.synthetic import default_message
from jimi_bringup.vicon_latency import ViconLatencyError, measure_latency
from jimi_hardware.vicon_calibration import load_calibration

TRUE_LAG = 0.0043  # poses stamped this late beyond the bridge's latency [s]
BRIDGE_LATENCY = 0.003  # the bridge's `latency` during the record [s]


def _stamp(store, t: float):
    sec = math.floor(t)
    return store.types['builtin_interfaces/msg/Time'](sec=sec, nanosec=round((t - sec) * 1e9))


def _angles(t: np.ndarray) -> dict[str, np.ndarray]:
    """Link angles [rad] of a robot swinging its joints (two tones per joint)."""
    body = 0.05 * np.sin(2 * np.pi * 0.7 * t)
    hip = 0.25 * np.sin(2 * np.pi * 1.9 * t) + 0.08 * np.sin(2 * np.pi * 4.1 * t + 1.0)
    knee = -1.2 + 0.3 * np.sin(2 * np.pi * 2.3 * t + 0.4) + 0.05 * np.sin(2 * np.pi * 6.0 * t)
    return {
        'body': body,
        'thigh': body + hip,
        'shank': body + hip + knee,
        'hip': hip,
        'knee': knee,
    }


def write_bag(
    path: Path,
    *,
    duration: float = 4.0,
    encoder_sign: float = 1.0,
    diagnostics: bool = True,
    bodies: tuple[str, ...] = ('body', 'thigh', 'shank'),
) -> None:
    """joint_states at 1 kHz, the Vicon bodies at 100 Hz stamped TRUE_LAG late, diagnostics."""
    store = workspace_typestore()
    rng = np.random.default_rng(3)
    t0 = 1000.0
    writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    js_type, pose_type = 'sensor_msgs/msg/JointState', 'geometry_msgs/msg/PoseStamped'
    diag_type = 'diagnostic_msgs/msg/DiagnosticArray'
    js = writer.add_connection('/joint_states', js_type, typestore=store)
    poses = {
        b: writer.add_connection(f'/vicon/{b}/pose', pose_type, typestore=store) for b in bodies
    }
    diag = writer.add_connection('/diagnostics', diag_type, typestore=store)
    t_enc = np.arange(0.0, duration, 1e-3)
    q = _angles(t_enc)
    messages = []
    for k, t in enumerate(t_enc):
        msg = default_message(
            store, js_type, name=['hip', 'knee'],
            position=encoder_sign * np.array([q['hip'][k], q['knee'][k]]),
        )  # fmt: skip
        msg.header.stamp = _stamp(store, t0 + t)
        messages.append((t, js, store.serialize_cdr(msg, js_type)))
    t_vicon = np.arange(0.0, duration, 0.01)
    truth = _angles(t_vicon)  # captured at t_vicon, stamped TRUE_LAG later
    for k, t in enumerate(t_vicon):
        for body in bodies:
            theta = truth[body][k] + rng.normal(0.0, 0.002)
            msg = default_message(store, pose_type)
            msg.pose.orientation.y, msg.pose.orientation.w = (
                -math.sin(theta / 2),
                math.cos(theta / 2),
            )
            msg.header.stamp = _stamp(store, t0 + t + TRUE_LAG)
            messages.append((t + TRUE_LAG, poses[body], store.serialize_cdr(msg, pose_type)))
    if diagnostics:
        kv_type, status_type = (
            'diagnostic_msgs/msg/KeyValue',
            'diagnostic_msgs/msg/DiagnosticStatus',
        )
        for t in np.arange(0.5, duration, 1.0):
            value = store.types[kv_type](key='latency_s', value=f'{BRIDGE_LATENCY:.5f}')
            status = default_message(
                store, status_type, name='vicon_bridge: stream', values=[value]
            )
            msg = default_message(store, diag_type, status=[status])
            msg.header.stamp = _stamp(store, t0 + t)
            messages.append((t, diag, store.serialize_cdr(msg, diag_type)))
    for t, conn, raw in sorted(messages, key=lambda m: m[0]):
        writer.write(conn, int((t0 + t) * 1e9), raw)
    writer.close()


def test_the_latency_is_the_bridges_plus_the_shift_between_vicon_and_encoder_angles(tmp_path):
    write_bag(tmp_path / 'bag')
    report = measure_latency(tmp_path / 'bag')
    assert [f.joint for f in report.fits] == ['hip', 'knee']
    for fit in report.fits:
        assert fit.lag == pytest.approx(TRUE_LAG, abs=3e-4)
        assert fit.gain == pytest.approx(1.0, abs=0.02)
    assert report.recorded_latency_source == 'diagnostics'
    assert report.latency == pytest.approx(BRIDGE_LATENCY + TRUE_LAG, abs=3e-4)


def test_the_verb_writes_the_latency_where_the_bridge_reads_it(tmp_path, capsys):
    write_bag(tmp_path / 'bag')
    file = tmp_path / 'calibration.yaml'
    assert main.main(['vicon', 'latency', str(tmp_path / 'bag'), '--write', str(file)]) == 0
    out = capsys.readouterr().out
    assert 'hip' in out and 'knee' in out and 'written to' in out
    stored = load_calibration(file)
    assert stored is not None and stored.transform is None
    assert stored.latency == pytest.approx(BRIDGE_LATENCY + TRUE_LAG, abs=3e-4)


def test_without_bridge_diagnostics_the_recorded_latency_must_be_given(tmp_path):
    write_bag(tmp_path / 'bag', diagnostics=False)
    with pytest.raises(ViconLatencyError, match='--recorded-latency'):
        measure_latency(tmp_path / 'bag')
    report = measure_latency(tmp_path / 'bag', recorded_latency=0.0)
    assert report.recorded_latency_source == 'given'
    assert report.latency == pytest.approx(TRUE_LAG, abs=3e-4)


def test_an_encoder_counting_against_vicon_is_named_not_fitted(tmp_path):
    write_bag(tmp_path / 'bag', encoder_sign=-1.0)
    with pytest.raises(ViconLatencyError, match='rotor_direction'):
        measure_latency(tmp_path / 'bag')


def test_a_bag_without_a_body_the_joints_need_names_the_topic(tmp_path, capsys):
    write_bag(tmp_path / 'bag', bodies=('body', 'thigh'))
    with pytest.raises(ViconLatencyError, match=r'/vicon/shank/pose'):
        measure_latency(tmp_path / 'bag')
    assert measure_latency(tmp_path / 'bag', joints=('hip',)).fits[0].joint == 'hip'
    assert main.main(['vicon', 'latency', str(tmp_path / 'bag')]) == 1
    assert '/vicon/shank/pose' in capsys.readouterr().err
    with pytest.raises(ViconLatencyError, match='allowed a subset'):
        measure_latency(tmp_path / 'bag', joints=('ankle',))
