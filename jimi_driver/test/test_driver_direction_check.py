"""The encoder direction check: the routine on its own, and DriverCore against emulated boards.

The emulated joint presses an upper end stop just past its start (the harness holding the leg),
so a positive duty winds the spring up; a board whose encoder counts backwards, or a boards
file with the wrong hypo_direction, must be named as such.
"""

import dataclasses

import pytest
from test_driver_core import Rig

from jimi_driver.direction_check import DirectionCheck, DirectionCheckSettings
from jimi_driver.errors import ConfigError, SessionError
from jimi_hardware.board_emulator_core import DcMotorPhysics


def _pressing(**kwargs) -> DcMotorPhysics:
    return DcMotorPhysics(joint_stop=0.005, stop_side=1, **kwargs)


def _run_offline(physics: DcMotorPhysics, rotor_direction: int = 1, hypo_direction: int = 1):
    """The routine against the physics directly, 1 ms samples (no UDP)."""
    check = DirectionCheck(rotor_direction)
    t, duty = 0.0, 0.0
    scale = 2.0 * 3.141592653589793 / physics.counts_per_rev
    while not check.finished:
        sample = physics.step(1e-3, duty)
        t += 1e-3
        duty = check.step(
            t,
            rotor_direction * sample.rotor_count * scale,
            hypo_direction * sample.hypo_count * scale,
        )
    return check


def test_a_correctly_wired_board_passes_and_the_motor_comes_back():
    physics = _pressing()
    check = _run_offline(physics)
    report = check.result
    assert report is not None and report.ok, report
    assert report.rotor_counts_moved > 0.05 and report.spring_excursion > 2e-3
    assert abs(physics.rotor_angle) < 1.0  # back near the start (the pulse went 1.5 rad out)


@pytest.mark.parametrize(
    ('physics', 'rotor_direction', 'hypo_direction', 'rotor_ok', 'hypo_ok', 'says'),
    [
        (_pressing(rotor_counts_sign=-1), 1, 1, False, None, 'counts AGAINST the motor'),
        (_pressing(rotor_counts_sign=-1), -1, 1, False, None, 'swap two motor phases'),
        (_pressing(), 1, -1, True, False, 'hypo_direction is wrong'),
        (_pressing(), -1, -1, True, True, 'hypo_direction right'),  # both flipped: consistent
        (DcMotorPhysics(), 1, 1, True, None, 'hypo_direction not checked'),  # spring unloaded
        (DcMotorPhysics(bus_voltage=0.0), 1, 1, None, None, 'motor unpowered'),
    ],
)
def test_each_wrong_sign_is_named(
    physics, rotor_direction, hypo_direction, rotor_ok, hypo_ok, says
):
    report = _run_offline(physics, rotor_direction, hypo_direction).result
    assert report is not None
    assert (report.rotor_ok, report.hypo_ok) == (rotor_ok, hypo_ok), report.message
    assert says in report.message


def test_settings_out_of_range_are_refused_by_name():
    with pytest.raises(ConfigError, match=r'duty = 0.5 is out of range: allowed \[0.005, 0.3\]'):
        DirectionCheckSettings(duty=0.5)
    with pytest.raises(ConfigError, match='rotor_direction = 0'):
        DirectionCheck(0)


def test_the_driver_checks_each_board_and_refuses_while_armed():
    r = Rig(hip_physics=_pressing(rotor_counts_sign=-1), knee_physics=_pressing())
    r.configs['knee'] = dataclasses.replace(r.configs['knee'], hypo_direction=-1)
    r.core.links['knee'].config = r.configs['knee']
    r.start()
    try:
        reports = r.core.check_directions([], timeout=5.0)
        assert reports['hip'].rotor_ok is False and 'AGAINST' in reports['hip'].message
        assert reports['knee'].rotor_ok and reports['knee'].hypo_ok is False
        assert r.boards['hip'].status_log()[-1].applied_duty == 0.0  # left at rest
        ok, message = r.core.arm(True)
        assert ok, message
        with pytest.raises(SessionError, match='check_directions hip: refused, disarm first'):
            r.core.check_directions(['hip'], timeout=5.0)
    finally:
        r.stop()
