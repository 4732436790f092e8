"""Vicon calibration: the backboard frame from its markers, the latency from joint angles."""

import math

import numpy as np
import pytest

from jimi_hardware.errors import ConfigError
from jimi_hardware.vicon_calibration import (
    MARKERS,
    Backboard,
    CalibrationError,
    combined_lag,
    estimate_latency,
    fit_frame,
    load_calibration,
    save_calibration,
)
from jimi_hardware.vicon_frames import BACKBOARD_TILT, ViconToWorld, rot_x, rot_z
from jimi_hardware.vicon_stream import ViconItem


def _markers(board, tilt, yaw, origin, rng=None, noise=0.0):
    """The markers' Vicon positions [m] for a board placed by (tilt, yaw, origin)."""
    R = rot_z(yaw) @ rot_x(-tilt)
    out = {}
    for role, p in board.world_positions().items():
        out[role] = R @ p + np.asarray(origin)
        if rng is not None:
            out[role] = out[role] + noise * rng.standard_normal(3)
    return out


@pytest.mark.parametrize('seed', range(5))
def test_the_frame_of_a_randomly_placed_board_is_recovered_from_noisy_markers(seed):
    rng = np.random.default_rng(seed)
    board = Backboard(
        bottom_left=(rng.uniform(-1, 0), rng.uniform(-0.2, 0.2), rng.uniform(0, 0.3))
    )
    tilt, yaw = rng.uniform(0.05, 0.5), rng.uniform(-math.pi, math.pi)
    origin = rng.uniform(-3.0, 3.0, 3)
    fit = fit_frame(_markers(board, tilt, yaw, origin, rng, noise=2e-4), board)
    assert fit.transform.tilt == pytest.approx(tilt, abs=1e-3)
    assert fit.transform.yaw == pytest.approx(yaw, abs=1e-3)
    assert np.allclose(fit.transform.origin, origin, atol=2e-3)
    assert fit.width == pytest.approx(board.width, abs=1e-3)
    assert fit.misfit < 1e-3
    # a point of the robot's plane seen by Vicon comes back where it is in world
    world = np.array([0.3, 0.0, 0.9])
    mm = (rot_z(yaw) @ rot_x(-tilt) @ world + origin) * 1e3
    position, _ = fit.transform.apply(ViconItem('body', tuple(mm), (0.1, 0.0, 0.0)))
    assert np.allclose(position, world, atol=3e-3)


def test_the_thesis_board_in_an_unmoved_vicon_frame_gives_the_bridge_defaults():
    board = Backboard()
    fit = fit_frame(_markers(board, BACKBOARD_TILT, 0.0, (0.0, 0.0, 0.0)), board)
    default = ViconToWorld()
    assert fit.transform.tilt == pytest.approx(default.tilt, abs=1e-12)
    assert fit.transform.yaw == pytest.approx(0.0, abs=1e-12)
    assert np.allclose(fit.transform.origin, 0.0, atol=1e-12)


def test_bad_marker_sets_are_refused_naming_what_is_wrong():
    board = Backboard()
    good = _markers(board, 0.27, 0.4, (1.0, 2.0, 0.0))
    with pytest.raises(CalibrationError, match=r"not seen: \['top_right'\]"):
        fit_frame({k: v for k, v in good.items() if k != 'top_right'}, board)
    diagonal = dict(good, bottom_left=good['top_right'], top_right=good['bottom_left'])
    with pytest.raises(CalibrationError, match=r'1\.000 m in width, the board says 1\.700'):
        fit_frame(diagonal, board)
    upside_down = dict(
        good,
        bottom_left=good['top_left'],
        top_left=good['bottom_left'],
        bottom_right=good['top_right'],
        top_right=good['bottom_right'],
    )
    with pytest.raises(CalibrationError, match='top markers are below'):
        fit_frame(upside_down, board)
    normal = (rot_z(0.4) @ rot_x(-0.27))[:, 1]  # out of the board's plane
    moved = dict(good, top_right=good['top_right'] + 0.03 * normal)
    with pytest.raises(CalibrationError, match='not a flat rectangle'):
        fit_frame(moved, Backboard(tolerance=0.005))
    rolled = _markers(board, 0.27, 0.0, (0.0, 0.0, 0.0))
    a = 0.08  # the whole board rolled about Vicon y: its bottom edge is not level
    roll = np.array([[math.cos(a), 0, -math.sin(a)], [0, 1, 0], [math.sin(a), 0, math.cos(a)]])
    with pytest.raises(CalibrationError, match='not level'):
        fit_frame({k: roll @ v for k, v in rolled.items()}, board)
    with pytest.raises(ConfigError, match=r'width = 0\.01 m'):
        Backboard(width=0.01)


def _joint_motion(t):
    """A harness excitation: a few sines, ~0.15 rad [rad]."""
    return 0.3 + 0.1 * np.sin(2 * np.pi * 0.7 * t) + 0.05 * np.sin(2 * np.pi * 2.3 * t + 1.0)


@pytest.mark.parametrize('lag', [0.0063, -0.002, 0.0148])
def test_the_latency_is_the_shift_between_encoder_and_vicon_angles(lag):
    rng = np.random.default_rng(3)
    t_enc = np.arange(0.0, 20.0, 1e-3) + 5e-5 * rng.standard_normal(20000)
    counts = 2 * np.pi / (8192 * 5)  # quantized joint angle [rad]
    q_enc = np.floor(_joint_motion(t_enc) / counts) * counts
    capture = np.arange(0.0, 20.0, 2e-3)
    q_vic = _joint_motion(capture) - 0.04 + 2e-3 * rng.standard_normal(capture.size)
    fit = estimate_latency('knee', t_enc, q_enc, capture + lag, q_vic)
    assert fit.lag == pytest.approx(lag, abs=3e-4)
    assert fit.gain == pytest.approx(1.0, abs=0.01)
    assert fit.offset == pytest.approx(0.04, abs=2e-3)
    assert fit.rms < 5e-3
    hip = estimate_latency('hip', t_enc, q_enc, capture + lag + 0.001, q_vic)
    assert min(fit.lag, hip.lag) < combined_lag([fit, hip]) < max(fit.lag, hip.lag)


def test_records_that_cannot_give_a_latency_are_refused_with_the_reason():
    t = np.arange(0.0, 10.0, 1e-3)
    q = _joint_motion(t)
    with pytest.raises(CalibrationError, match='rotor_direction'):
        estimate_latency('hip', t, q, t + 0.005, -q)
    with pytest.raises(CalibrationError, match='barely moved'):
        estimate_latency('hip', t, 0.3 + 0.001 * np.sin(t), t, 0.3 + 0.001 * np.sin(t))
    with pytest.raises(CalibrationError, match='overlap'):
        estimate_latency('hip', t, q, t + 20.0, q)
    with pytest.raises(CalibrationError, match='edge of the search'):
        estimate_latency('hip', t, q, t + 0.2, q, max_lag=0.05)


def test_a_calibration_file_keeps_the_frame_and_the_latency_written_separately(tmp_path):
    path = tmp_path / 'vicon.yaml'
    assert load_calibration(path) is None
    frame = ViconToWorld(0.25, -1.2, (0.5, -0.25, 0.125))
    save_calibration(path, transform=frame)
    save_calibration(path, latency=0.0071)
    stored = load_calibration(path)
    assert stored is not None and stored.transform == frame and stored.latency == 0.0071
    path.write_text('latency: 3.0\n')
    with pytest.raises(ConfigError, match=r'latency = 3.0 s is out of range'):
        load_calibration(path)
    path.write_text('- a list\n')
    with pytest.raises(ConfigError, match='not a Vicon calibration file'):
        load_calibration(path)
    assert list(MARKERS) == list(Backboard().world_positions())
