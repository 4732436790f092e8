"""Calibration routine on the emulator's physics; board and calibration YAML contracts."""

import math
from pathlib import Path

import pytest
import yaml

from jimi_driver.calibration import CalibrationRoutine, CalibrationSettings, Phase
from jimi_driver.errors import CalibrationError, ConfigError
from jimi_hardware.board_config import (
    Calibration,
    boards_from_dict,
    default_path,
    load_boards,
    load_calibrations,
    save_calibrations,
)
from jimi_hardware.board_emulator_core import DcMotorPhysics

TICK = 2 * math.pi / 8192  # encoder resolution [rad]


def run_routine(physics: DcMotorPhysics, routine: CalibrationRoutine, seconds: float = 10.0):
    dt, duty, t = 1e-3, 0.0, 0.0
    scale = 2 * math.pi / physics.counts_per_rev
    while t < seconds and not routine.finished:
        sample = physics.step(dt, duty)
        t += dt
        duty = routine.step(t, sample.rotor_count * scale, sample.hypo_count * scale)
    return t


@pytest.mark.parametrize(('stop', 'side'), [(-2.5, -1), (2.8, 1)])
def test_routine_recovers_spring_zero_and_joint_offset(stop, side):
    # Power-up: rotor encoder zero 3.1 rad away from theta_r = 0, hypo encoder reads 0.41 rad
    # at zero deflection, joint starting at 0.3 rad (free). The stop is where the YAML says.
    physics = DcMotorPhysics(
        joint_stop=stop, stop_side=side, rotor_zero=3.1, hypo_zero=0.41, rotor_angle=17 * 0.3
    )
    routine = CalibrationRoutine(17.0, 1.0, stop, side, rotor_direction=1)
    run_routine(physics, routine)
    assert routine.phase is Phase.DONE, routine.error
    result = routine.result
    assert result is not None
    assert result.spring_zero == pytest.approx(0.41, abs=TICK)
    # The joint pressed its stop and loaded the spring: that must not bias the offset.
    assert abs(physics.spring_deflection) > 0.02
    scale = 2 * math.pi / 8192
    sample = physics.step(1e-3, 0.0)
    theta_e = sample.hypo_count * scale - result.spring_zero
    theta_j = (sample.rotor_count * scale / 17.0 - theta_e) + result.joint_offset
    assert theta_j == pytest.approx(physics.joint_angle, abs=3 * TICK)
    assert theta_e == pytest.approx(physics.spring_deflection, abs=2 * TICK)


def test_a_joint_stopped_by_a_board_that_cut_its_output_is_not_at_the_stop():
    # The host stalls mid-homing (CI saw it on a loaded machine): the board's command watchdog
    # cuts the output for 0.5 s, the joint stops wherever it is and the status says duty 0.
    # That standstill must not be taken for the stop (it gave joint_offset = -2.5 rad).
    physics = DcMotorPhysics(joint_stop=-2.5, stop_side=-1, hypo_zero=0.05)
    routine = CalibrationRoutine(17.0, 1.0, -2.5, -1, rotor_direction=1)
    dt, duty, t, scale = 1e-3, 0.0, 0.0, 2 * math.pi / 8192
    cut = None
    while t < 15.0 and not routine.finished:
        if routine.phase is Phase.HOMING and cut is None and physics.joint_angle < -0.2:
            cut = (t, t + 0.5)
        applied = 0.0 if cut is not None and cut[0] <= t < cut[1] else duty
        sample = physics.step(dt, applied)
        t += dt
        duty = routine.step(t, sample.rotor_count * scale, sample.hypo_count * scale, applied)
        if cut is not None and t < cut[1]:
            assert not routine.finished, f'stall taken at {physics.joint_angle:.3f} rad'
    assert cut is not None and routine.phase is Phase.DONE, routine.error
    assert routine.result is not None
    assert physics.joint_angle == pytest.approx(-2.5)
    # the offset brings the raw joint angle (rotor at its power-up zero = 0) to the stop
    theta_e = physics.spring_deflection
    raw_joint = physics.rotor_angle / 17.0 - theta_e
    assert raw_joint + routine.result.joint_offset == pytest.approx(-2.5, abs=3 * TICK)


def test_a_joint_held_by_friction_short_of_the_stop_does_not_count_and_says_why():
    # Duty applied, joint not moving, spring not loaded towards the stop: friction, not the
    # stop. The routine keeps pushing and its timeout names the unloaded spring.
    settings = CalibrationSettings(settle_time=0.1, timeout=1.0)
    routine = CalibrationRoutine(17.0, 1.0, -2.5, -1, 1, settings)
    t, duty = 0.0, 0.0
    while t < 2.0 and not routine.finished:
        t += 1e-3
        duty = routine.step(t, 3.0, 0.41 - 0.002, applied_duty=duty)
    assert routine.phase is Phase.FAILED
    assert 'spring deflection 0.0000 rad' in routine.error
    assert 'needs >= 0.01 rad towards the stop' in routine.error


def test_routine_times_out_without_a_stop():
    physics = DcMotorPhysics()  # no stop: the joint never stalls
    routine = CalibrationRoutine(17.0, 1.0, -2.5, -1, 1, CalibrationSettings(timeout=1.0))
    run_routine(physics, routine, seconds=3.0)
    assert routine.phase is Phase.FAILED and 'timeout' in routine.error
    with pytest.raises(CalibrationError, match='timeout'):
        routine.raise_if_failed()
    assert routine.step(5.0, 0.0, 0.0) == 0.0  # a failed routine commands zero duty


def test_failed_routine_commands_zero():
    routine = CalibrationRoutine(17.0, 1.0, 0.0, -1, 1)
    routine.fail('e-stop during calibration')
    assert routine.step(0.0, 0.0, 0.0) == 0.0 and routine.error == 'e-stop during calibration'


def test_settings_out_of_range_are_refused():
    with pytest.raises(ConfigError, match=r'homing_duty = 0.9 is out of range'):
        CalibrationSettings(homing_duty=0.9)


def test_calibration_yaml_round_trip_and_merge(tmp_path: Path):
    path = tmp_path / 'sub' / 'cal.yaml'
    hip = Calibration(1, 0.41, -0.18, 12.5, 1.7e9)
    knee = Calibration(2, -0.02, 0.33, 13.0, 1.7e9)
    save_calibrations(path, {'hip': hip})
    save_calibrations(path, {'knee': knee})
    assert load_calibrations(path) == {'hip': hip, 'knee': knee}
    assert load_calibrations(tmp_path / 'missing.yaml') == {}
    path.write_text('calibrations: {hip: {board_id: 1}}')
    with pytest.raises(ConfigError, match="entry 'hip' is invalid"):
        load_calibrations(path)


def test_shipped_boards_files_are_valid():
    for name in ('boards.yaml', 'boards_sim.yaml'):
        boards = load_boards(default_path(name))
        assert set(boards) == {'hip', 'knee'}
        assert boards['knee'].wiring_limit < math.inf  # the foot's wiring guard (8.1)


def _raw():
    path = default_path('boards_sim.yaml')
    return yaml.safe_load(path.read_text())


@pytest.mark.parametrize(
    ('key', 'value', 'match'),
    [
        ('max_duty', 1.2, r'boards.hip.max_duty = 1.2 is out of range: allowed \[0, 1\]'),
        ('rotor_direction', 2, r'rotor_direction = 2: allowed \+1 or -1'),
        ('address', '300.1.1.1', 'not an IPv4 address'),
        ('joint_min', 3.0, 'joint_min = 3.0 must be < joint_max'),
        ('colour', 'red', r"unknown key\(s\) \['colour'\]"),
    ],
)
def test_bad_board_entries_are_refused_by_name(key, value, match):
    raw = _raw()
    raw['boards']['hip'][key] = value
    with pytest.raises(ConfigError, match=match):
        boards_from_dict(raw, 'test')


def test_wiring_limit_inside_the_joint_range_is_refused():
    raw = _raw()
    raw['boards']['knee']['wiring_limit'] = 1.0
    with pytest.raises(ConfigError, match=r'wiring_limit = 1\.0 is inside the joint range'):
        boards_from_dict(raw, 'test')


def test_duplicate_board_ids_are_refused():
    raw = _raw()
    raw['boards']['knee']['board_id'] = raw['boards']['hip']['board_id']
    with pytest.raises(ConfigError, match='must be unique'):
        boards_from_dict(raw, 'test')
