"""YAML <-> message conversions of `jimi topic pub/echo` (rosidl introspection), pure."""

import math

import pytest
from rclpy.serialization import deserialize_message, serialize_message
import yaml

from jimi_bringup.cli import conversions as conv
from jimi_bringup.cli.errors import MessageFieldError, UnknownTypeError
from jimi_msgs.msg import ActuatorCommand, HypoSeaEstimate  # type: ignore[attr-defined]


def test_type_names_with_and_without_msg_resolve_to_the_same_class() -> None:
    assert conv.resolve_type('jimi_msgs/msg/ActuatorCommand') is ActuatorCommand
    assert conv.resolve_type('jimi_msgs/ActuatorCommand') is ActuatorCommand
    assert conv.type_name_of(ActuatorCommand()) == 'jimi_msgs/msg/ActuatorCommand'


@pytest.mark.parametrize(
    ('name', 'match'),
    [
        ('jimi_msgs/Foo', r'jimi_msgs\.msg has no Foo .*ActuatorCommand'),
        ('jimi_msgs/actuatorcommand', r'not a type name'),
        ('nopkg/msg/Thing', r'no Python package nopkg\.msg'),
        ('ActuatorCommand', r'not a type name'),
        ('jimi_msgs/Actuatorcommand', r'did you mean jimi_msgs/msg/ActuatorCommand'),
    ],
)
def test_unknown_types_are_refused_with_a_reason(name: str, match: str) -> None:
    with pytest.raises(UnknownTypeError, match=match):
        conv.resolve_type(name)


def test_yaml_sets_nested_array_and_scalar_fields_and_keeps_defaults() -> None:
    msg = conv.yaml_to_message(
        HypoSeaEstimate,
        '{name: hip, filter: 2, state: [1, 2, 3.5, 4], parameter_names: [K_T, R_m],'
        ' parameters: [0.05, 1.2], header: {stamp: {sec: 7, nanosec: 9}, frame_id: w}}',
    )
    assert msg.name == 'hip' and msg.filter == 2
    assert list(msg.state) == [1.0, 2.0, 3.5, 4.0]
    assert list(msg.parameter_names) == ['K_T', 'R_m']
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id) == (7, 9, 'w')
    assert msg.joint_torque == 0.0  # untouched default


def test_echo_yaml_parses_back_to_an_equal_message() -> None:
    msg = conv.yaml_to_message(
        HypoSeaEstimate,
        '{name: knee, state: [0.1, -2, 3, 1e-9], parameters: [.nan, 1.5], samples_fused: 12}',
    )
    text = conv.to_yaml(msg)
    back = conv.data_to_message(HypoSeaEstimate, yaml.safe_load(text))
    assert math.isnan(back.parameters[0])
    msg.parameters[0] = back.parameters[0] = 0.0  # NaN != NaN
    assert back == msg
    # and the CDR serialization of both agrees (the message is complete)
    assert deserialize_message(serialize_message(back), HypoSeaEstimate) == msg


def test_echo_yaml_is_block_style_in_field_order_like_ros2() -> None:
    text = conv.to_yaml(ActuatorCommand(name='hip', mode=1, setpoint=0.25))
    lines = text.splitlines()
    assert lines[0] == 'header:' and lines[1] == '  stamp:'
    assert lines.index('name: hip') < lines.index('mode: 1') < lines.index('setpoint: 0.25')


@pytest.mark.parametrize(
    ('text', 'match'),
    [
        ('{mode: [', r'malformed YAML'),
        ('{mod: 1}', r"unknown field 'mod' .*did you mean 'mode'"),
        ('{header: {stamp: {sek: 1}}}', r"unknown field 'header\.stamp\.sek'"),
        ('{mode: 300}', r"'mode': 300 is out of the uint8 range \[0, 255\]"),
        ('{mode: -1}', r'out of the uint8 range'),
        ('{mode: 1.5}', r"'mode': expected an integer"),
        ('{setpoint: fast}', r"'setpoint': expected a number"),
        ('{setpoint: true}', r"'setpoint': expected a number"),
        ('{name: [1]}', r"'name': expected a string"),
        ('[1, 2]', r'needs a mapping of fields'),
        ('{header: 3}', r"'header' \(std_msgs/msg/Header\) needs a mapping"),
    ],
)
def test_bad_yaml_names_the_field_and_the_problem(text: str, match: str) -> None:
    with pytest.raises(MessageFieldError, match=match):
        conv.yaml_to_message(ActuatorCommand, text)


def test_fixed_size_arrays_must_have_their_size() -> None:
    with pytest.raises(MessageFieldError, match=r"'state': expected exactly 4 elements, got 3"):
        conv.yaml_to_message(HypoSeaEstimate, '{state: [1, 2, 3]}')
    with pytest.raises(MessageFieldError, match=r"'state\[1\]': expected a number"):
        conv.yaml_to_message(HypoSeaEstimate, '{state: [1, x, 3, 4]}')


def test_now_and_auto_stamp_with_the_given_clock() -> None:
    ns = 1_700_000_123_456_789_012
    msg = conv.yaml_to_message(ActuatorCommand, '{header: auto}', now=lambda: ns)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (1_700_000_123, 456_789_012)
    msg = conv.yaml_to_message(ActuatorCommand, '{header: {stamp: now}}', now=lambda: ns)
    assert msg.header.stamp.sec == 1_700_000_123
    with pytest.raises(MessageFieldError, match='need a clock'):
        conv.yaml_to_message(ActuatorCommand, '{header: auto}')


def test_field_paths_select_nested_values_and_indices() -> None:
    msg = conv.yaml_to_message(HypoSeaEstimate, '{state: [1, 2, 3, 4], header: {frame_id: f}}')
    assert conv.get_field(msg, 'header.frame_id') == 'f'
    assert conv.get_field(msg, 'state.2') == 3.0
    assert conv.to_yaml(conv.get_field(msg, 'header.stamp')) == 'sec: 0\nnanosec: 0'
    with pytest.raises(MessageFieldError, match=r"no field 'header\.nope'"):
        conv.get_field(msg, 'header.nope')
    with pytest.raises(MessageFieldError, match=r"'state\.9': index out of range"):
        conv.get_field(msg, 'state.9')


def test_byte_fields_echo_as_integers() -> None:
    from diagnostic_msgs.msg import DiagnosticStatus

    data = conv.message_to_data(DiagnosticStatus(level=DiagnosticStatus.WARN))
    assert data['level'] == 1
