"""Joint range sweep on the emulator's physics (after the real calibration routine), and the
boards file edit that stores its result without losing the file's comments."""

import math
from pathlib import Path

import pytest
import yaml

from jimi_driver.calibration import CalibrationRoutine, Phase
from jimi_driver.errors import ConfigError
from jimi_driver.limit_sweep import LimitSweep, SweepPhase, SweepSettings
from jimi_hardware.board_config import Calibration, default_path, load_boards
from jimi_hardware.board_emulator_core import DcMotorPhysics
from jimi_hardware.boards_file_edit import set_board_values

SCALE = 2 * math.pi / 8192  # encoder resolution [rad]
G_ER = 17.0


def drive(physics: DcMotorPhysics, routine, seconds: float, t: float = 0.0) -> float:
    """Step the physics at 1 kHz with the routine's duty until it finishes; the end time [s]."""
    duty, end = 0.0, t + seconds
    while t < end and not routine.finished:
        sample = physics.step(1e-3, duty)
        t += 1e-3
        duty = routine.step(t, sample.rotor_count * SCALE, sample.hypo_count * SCALE)
    return t


def calibrated(physics: DcMotorPhysics, reference: float, side: int) -> tuple[Calibration, float]:
    routine = CalibrationRoutine(G_ER, 1.0, reference, side, rotor_direction=1)
    t = drive(physics, routine, 20.0)
    assert routine.phase is Phase.DONE and routine.result is not None, routine.error
    r = routine.result
    return Calibration(1, r.spring_zero, r.joint_offset, r.board_time, 0.0), t


@pytest.mark.parametrize(('low', 'high', 'side'), [(-2.5, 1.9, -1), (-0.4, 2.8, 1)])
def test_the_sweep_finds_both_stops_of_a_calibrated_joint(low, high, side):
    """Encoders powered up anywhere, calibrated against the stop of `side`: the sweep reads
    both stops as true joint angles and the calibration side at its reference_angle."""
    reference = low if side < 0 else high
    physics = DcMotorPhysics(
        joint_stop=reference, stop_side=side, other_stop=high if side < 0 else low,
        rotor_zero=2.3, hypo_zero=-0.2, rotor_angle=G_ER * 0.5 * (low + high),
    )  # fmt: skip
    calibration, t = calibrated(physics, reference, side)
    sweep = LimitSweep(G_ER, 1.0, calibration, 1, reference, side, wiring_limit=3.5)
    drive(physics, sweep, 40.0, t)
    assert sweep.phase is SweepPhase.DONE, sweep.error
    r = sweep.result
    assert r is not None
    assert r.stop_min == pytest.approx(low, abs=3 * SCALE)
    assert r.stop_max == pytest.approx(high, abs=3 * SCALE)
    assert (r.joint_min, r.joint_max) == pytest.approx((low + 0.05, high - 0.05), abs=3 * SCALE)
    assert r.reference_error == pytest.approx(0.0, abs=3 * SCALE)
    assert physics.spring_deflection > 0.0  # it ended pressing the upper stop, duty now zero
    assert sweep.step(t + 100.0, 0.0, 0.0) == 0.0


def test_a_calibration_taken_elsewhere_shows_as_a_reference_error():
    physics = DcMotorPhysics(joint_stop=-2.5, stop_side=-1, other_stop=1.9)
    calibration, t = calibrated(physics, -2.5, -1)
    shifted = Calibration(1, calibration.spring_zero, calibration.joint_offset + 0.1, 0.0, 0.0)
    sweep = LimitSweep(G_ER, 1.0, shifted, 1, -2.5, -1)
    drive(physics, sweep, 40.0, t)
    assert sweep.result is not None, sweep.error
    assert sweep.result.reference_error == pytest.approx(0.1, abs=3 * SCALE)


def test_a_joint_without_a_stop_before_its_wiring_limit_fails_and_stops_driving():
    physics = DcMotorPhysics(joint_stop=2.8, stop_side=1)  # no lower stop at all
    calibration, t = calibrated(physics, 2.8, 1)
    sweep = LimitSweep(G_ER, 1.0, calibration, 1, 2.8, 1, wiring_limit=3.5)
    drive(physics, sweep, 40.0, t)
    assert sweep.phase is SweepPhase.FAILED
    assert 'passed its wiring_limit 3.5 rad before a stop on the low side' in sweep.error
    assert sweep.step(t + 50.0, 0.0, 0.0) == 0.0
    slow = LimitSweep(G_ER, 1.0, calibration, 1, 2.8, 1, settings=SweepSettings(travel_timeout=1))
    drive(physics, slow, 5.0, t)
    assert slow.phase is SweepPhase.FAILED and 'no low stop within 1 s' in slow.error


def test_a_sweep_fails_on_an_abort_and_refuses_bad_settings():
    physics = DcMotorPhysics(joint_stop=-2.5, stop_side=-1, other_stop=1.9)
    calibration, t = calibrated(physics, -2.5, -1)
    sweep = LimitSweep(G_ER, 1.0, calibration, 1, -2.5, -1)
    assert sweep.step(t, 0.0, 0.0) != 0.0
    sweep.fail('e-stop during limit sweep')
    assert sweep.step(t + 0.001, 0.0, 0.0) == 0.0 and sweep.error == 'e-stop during limit sweep'
    with pytest.raises(ConfigError, match=r'margin = 2\.0 is out of range'):
        SweepSettings(margin=2.0)
    with pytest.raises(ConfigError, match='allowed \\+1 or -1'):
        LimitSweep(G_ER, 1.0, calibration, 0, -2.5, -1)


def test_the_boards_file_gets_the_range_and_keeps_its_comments(tmp_path: Path):
    file = tmp_path / 'boards.yaml'
    shipped = default_path().read_text()
    file.write_text(shipped)
    written = set_board_values(
        file, {'knee': {'joint_min': -0.35, 'joint_max': 2.75}}, 'swept by the test'
    )
    assert written == file.resolve()
    text = file.read_text()
    boards = load_boards(file)
    assert (boards['knee'].joint_min, boards['knee'].joint_max) == (-0.35, 2.75)
    assert (boards['hip'].joint_min, boards['hip'].joint_max) == (-2.5, 2.5)  # untouched
    assert '    joint_min: -0.35  # swept by the test' in text
    # every other line, comments included, is as it was
    changed = [a for a, b in zip(shipped.splitlines(), text.splitlines(), strict=True) if a != b]
    assert len(changed) == 2 and all('knee' not in c and 'joint_' in c for c in changed)


def test_a_boards_file_edit_that_is_not_valid_leaves_the_file_as_it_was(tmp_path: Path):
    file = tmp_path / 'boards.yaml'
    file.write_text(default_path().read_text())
    before = file.read_text()
    with pytest.raises(ConfigError, match=r'joint_min = 3\.0 must be < joint_max'):
        set_board_values(file, {'hip': {'joint_min': 3.0}})
    with pytest.raises(ConfigError, match="no board 'ankle'"):
        set_board_values(file, {'ankle': {'joint_min': 0.0}})
    assert file.read_text() == before
    data = yaml.safe_load(before)
    del data['boards']['hip']['joint_max']  # a key the entry lacks is added to it
    file.write_text(yaml.safe_dump(data, sort_keys=False))
    set_board_values(file, {'hip': {'joint_max': 2.0}})
    assert load_boards(file)['hip'].joint_max == 2.0
