"""Sensor models: encoder quantization, status loss, Vicon rate/latency/occlusion/tilt."""

import itertools
import math

import numpy as np
import pytest

from jimi_description.params import load_robot
from jimi_hardware.vicon_frames import ViconToWorld
from jimi_hardware.vicon_stream import ViconItem
from jimi_sim.physics import SensorConfig, SimConfig, Simulator
from jimi_sim.physics.sensors import SensorSuite


@pytest.fixture(scope='module')
def robot():
    return load_robot('design')


def _suite(robot, **sensor):
    cfg = SensorConfig(enabled=True, **sensor)
    sim = Simulator(robot, SimConfig(actuators='hyposea', sensors=cfg, seed=3))
    sim.reset('drop')
    return sim, SensorSuite(sim, cfg, seed=3)


def test_encoders_are_quantized_to_8192_counts_per_rev(robot):
    sim, suite = _suite(robot, current_noise_std=0.0)
    step = 2 * math.pi / 8192
    for _ in range(300):
        sim.step({'hip': 0.0, 'knee': 0.0})
        truth = sim.actuator_truth('knee')
        r = suite.status('knee')
        assert r is not None
        assert r.rotor_angle == pytest.approx(r.rotor_count * step, abs=1e-12)
        assert 0.0 <= truth.rotor_angle - r.rotor_angle < step + 1e-12
        assert 0.0 <= truth.spring_deflection - r.spring_deflection < step + 1e-12
        p = robot.actuators['knee']
        expected = (r.rotor_angle / p.G_er - r.spring_deflection) / p.G_je  # (4.31)
        assert r.joint_angle == pytest.approx(expected)


def test_status_loss_matches_the_configured_rate_and_shows_as_sequence_gaps(robot):
    _, suite = _suite(robot, status_loss=0.2)
    received = [suite.status('hip') for _ in range(20000)]
    kept = [r for r in received if r is not None]
    lost = len(received) - len(kept)
    assert lost / len(received) == pytest.approx(0.2, abs=0.015)
    gaps = sum(b.sequence - a.sequence - 1 for a, b in itertools.pairwise(kept))
    assert gaps + (kept[0].sequence - 1) + (20000 - kept[-1].sequence) == lost == suite.lost_status


def test_current_noise_has_the_configured_spread(robot):
    sim, suite = _suite(robot, current_noise_std=0.05)
    truth = sim.actuator_truth('hip').motor_current
    noise = np.array([suite.status('hip').motor_current - truth for _ in range(4000)])
    assert noise.std() == pytest.approx(0.05, rel=0.1)
    assert abs(noise.mean()) < 0.005


def test_vicon_rate_latency_and_occlusion(robot):
    sim, suite = _suite(robot, occlusions={'thigh': ((0.1, 0.2),)})
    readings = []
    for _ in range(400):
        sim.step({'hip': 0.0, 'knee': 0.0})
        readings += suite.vicon()
    frames = sorted({r.frame_number for r in readings})
    assert len(frames) == pytest.approx(400 * 1e-3 * 500, abs=6)  # 500 Hz, minus in flight
    latency = np.array([r.delivery_time - r.capture_time for r in readings])
    assert latency.min() >= 0.005 and latency.max() <= 0.010
    thigh = [r for r in readings if r.body == 'thigh']
    assert all(r.occluded == (0.1 <= r.capture_time < 0.2) for r in thigh)
    assert any(r.occluded for r in thigh)
    assert not any(r.occluded for r in readings if r.body != 'thigh')


def test_vicon_frame_tilt_is_undone_by_the_bridge_map(robot):
    """Our Vicon-frame poses, written as Tracker items, map back to world in vicon_core."""
    sim, suite = _suite(robot, vicon_position_noise_std=0.0, vicon_angle_noise_std=0.0)
    to_world = ViconToWorld()
    sim.step({'hip': 0.0, 'knee': 0.0})
    for r in suite.vicon() or [*suite.vicon()]:
        R = r.vicon_rotation
        ry = math.asin(R[0, 2])
        rx, rz = math.atan2(-R[1, 2], R[2, 2]), math.atan2(-R[0, 1], R[0, 0])
        item = ViconItem(r.body, tuple(r.vicon_position * 1e3), (rx, ry, rz))
        position, rotation = to_world.apply(item)
        np.testing.assert_allclose(position, r.position, atol=1e-12)
        np.testing.assert_allclose(rotation, r.rotation, atol=1e-12)
        assert abs(r.position[1]) < 1e-12  # the robot stays in the world x-z plane


def _stream(robot, seed):
    cfg = SensorConfig(enabled=True, status_loss=0.05, status_jitter_std=2e-5)
    sim = Simulator(robot, SimConfig(actuators='hyposea', sensors=cfg, seed=seed))
    sim.reset('drop')
    suite = SensorSuite(sim, cfg, seed=seed)
    out = []
    for _ in range(300):
        sim.step({'hip': 0.0, 'knee': 0.0})
        r = suite.status('knee')
        out.append(None if r is None else (r.stamp - sim.t, r.motor_current, r.sequence))
        out += [(v.body, v.delivery_time, *v.position) for v in suite.vicon()]
    return out


def test_sensor_streams_are_reproducible_by_seed_and_jitter_has_its_spread(robot):
    a, b, c = _stream(robot, 11), _stream(robot, 11), _stream(robot, 12)
    assert a == b  # same seed: the same losses, noise, latencies
    assert a != c
    jitter = np.array([s[0] for s in a if s is not None and len(s) == 3])
    assert jitter.std() == pytest.approx(2e-5, rel=0.2)
    assert 0 < sum(s is None for s in a) < 40  # ~5 % of 300 lost
