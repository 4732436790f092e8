"""Node parameters -> SimConfig (pure), real-time pacing, and message conversions."""

import math

import numpy as np
import pytest

from jimi_description.params import load_robot
from jimi_hardware.vicon_frames import quaternion_xyzw
from jimi_sim.errors import SimConfigError
from jimi_sim.physics import EventKind, SimConfig
from jimi_sim.physics.types import ContactEvent as CoreEvent
from jimi_sim.physics.types import RobotStateData
from jimi_sim.runner import SimRunner
from jimi_sim.settings import PARAMETERS, defaults, sim_config, terrain

pytest.importorskip('jimi_msgs.msg')
from jimi_msgs.msg import ActuatorCommand, ContactEvent, RobotState
from jimi_sim import conversions as cv


def test_defaults_build_a_valid_config_and_every_parameter_is_described():
    config = sim_config(defaults())
    assert config.actuators == 'hyposea' and config.sensors.enabled
    for name, (_, text, bounds, _) in PARAMETERS.items():
        assert text, name
        if bounds is not None:  # every number says its unit ([-] when dimensionless)
            assert '[' in text, f'{name}: no unit in {text!r}'


@pytest.mark.parametrize(
    ('name', 'value', 'message'),
    [
        ('status_loss', 2.0, r'status_loss = 2\.0 is out of range: allowed \[0, 1\]'),
        ('dt', 0.5, r'dt = 0\.5 is out of range'),
        ('contact', 'sand', r"contact = 'sand': allowed"),
        ('limit_policy', 'maybe', r"limit_policy = 'maybe': allowed \['zero', 'clamp'\]"),
        ('vicon_latency_max', 0.001, r'vicon_latency_max = 0\.001 is out of range'),
        ('terrain_boxes', [0.5, 1.0], r'terrain_boxes = \[0\.5, 1\.0\]: expected triples'),
    ],
)
def test_bad_parameters_are_refused_by_name_value_and_range(name, value, message):
    values = defaults()
    values[name] = value
    with pytest.raises(SimConfigError, match=message):
        sim_config(values)


def test_terrain_boxes_parse_as_triples():
    t = terrain([0.5, 1.0, 0.15, 2.0, 3.0, 0.05])
    assert t.height(0.7) == 0.15 and t.height(2.5) == 0.05 and t.height(1.5) == 0.0
    assert terrain([0.0]).boxes == ()


def test_pacing_follows_the_wall_clock_times_the_factor():
    r = SimRunner(load_robot('design'), SimConfig(actuators='ideal'), 'standing')
    assert r.steps_due(0.010, 0, 1.0, 20) == 10  # 10 ms of wall time at 1x: 10 steps
    assert r.steps_due(0.010, 4, 2.0, 50) == 16  # 2x, 4 already done
    assert r.steps_due(1.0, 0, 1.0, 20) == 20  # behind: capped per tick
    assert r.steps_due(0.002, 5, 1.0, 20) == 0  # ahead: wait
    assert r.steps_due(0.0, 0, 0.0, 20) == 20  # as fast as possible


def test_robot_state_message_carries_every_field_and_the_ground_truth_flag():
    fields = RobotStateData.__dataclass_fields__
    data = RobotStateData(
        **{name: float(k) + 0.5 for k, name in enumerate(fields)} | {'contact': 2}
    )
    msg = cv.robot_state(data, 12.25)
    for name in fields:
        assert getattr(msg, name) == getattr(data, name)
    assert msg.status_flags == RobotState.STATUS_GROUND_TRUTH
    assert cv.from_time(msg.header.stamp) == 12.25 and msg.header.frame_id == 'world'


def test_time_round_trip_and_event_message():
    for t in (0.0, 1e-3, 1.999999999, 12345.000001):
        assert cv.from_time(cv.to_time(t)) == pytest.approx(t, abs=1e-9)
    event = CoreEvent(EventKind.TOUCHDOWN, 0.2, 0.1, 0.0, 1.5, 8.0, 4.2, math.inf, 'x')
    msg = cv.contact_event(event)
    assert msg.kind == ContactEvent.TOUCHDOWN and msg.kind_name == 'TOUCHDOWN'
    assert msg.friction_ratio == 1e9  # inf is sent as a large finite ratio
    assert (msg.impulse_x, msg.impulse_z, msg.energy_loss) == (1.5, 8.0, 4.2)


def test_command_and_pose_conversions():
    msg = ActuatorCommand(name='knee', mode=3, setpoint=2.5, max_current=10.0)
    req = cv.command_request(msg, 0.75)
    assert (req.mode, req.setpoint, req.max_current, req.received) == (3, 2.5, 10.0, 0.75)
    r = SimRunner(load_robot('design'), SimConfig(actuators='hyposea'), 'standing')
    readings = []
    while not readings:
        readings = r.step().vicon
    reading = readings[0]
    pose = cv.pose(reading)
    q = pose.pose.orientation
    np.testing.assert_allclose((q.x, q.y, q.z, q.w), quaternion_xyzw(reading.rotation))
    p = pose.pose.position
    np.testing.assert_allclose((p.x, p.y, p.z), reading.position)


def test_occlusion_windows_parse_and_bad_ones_are_refused():
    values = defaults()
    values['vicon_occlusions'] = ['thigh:0.5:1.0', 'thigh:2:3', 'body:0:0.1']
    windows = sim_config(values).sensors.occlusions
    assert windows == {'thigh': ((0.5, 1.0), (2.0, 3.0)), 'body': ((0.0, 0.1),)}
    values['vicon_occlusions'] = ['foot:0:1']
    with pytest.raises(SimConfigError, match=r"vicon_occlusions entry 'foot:0:1'"):
        sim_config(values)
    values['vicon_occlusions'] = ['thigh:1.0:0.5']
    with pytest.raises(SimConfigError, match=r'sensors\.occlusions\[thigh\] end'):
        sim_config(values)
