import pytest

from jimi_control.errors import ControlParameterError
from jimi_control.gains import PARAMETERS, ControlGains


def test_defaults_are_table_5_1():
    g = ControlGains.defaults()
    # Table 5.1 of the thesis
    assert (g.stance_time, g.flight_time) == (0.2, 0.25)
    assert (g.K_cP, g.K_cD) == (50.0, 25.0)
    assert g.K_R == 3800.0
    # h_R is only the start of the apex adaptation here: 0.03 m, not Table 5.1's 0.1 m
    assert g.h_R == 0.03
    assert (g.K_lP, g.K_lD, g.K_thlP, g.K_thlD) == (300.0, 30.0, 300.0, 30.0)


def test_every_default_lies_in_its_range():
    for name, spec in PARAMETERS.items():
        assert spec.low <= spec.default <= spec.high, name
        assert spec.description and spec.unit, name


@pytest.mark.parametrize('name,value', [('K_R', 10.0), ('stance_time', 5.0), ('K_cP', -1.0)])
def test_out_of_range_is_refused_with_name_value_and_range(name, value):
    spec = PARAMETERS[name]
    with pytest.raises(
        ControlParameterError, match=rf'{name} = {value}.*\[{spec.low}, {spec.high}\]'
    ):
        ControlGains.defaults().with_updates({name: value})


def test_non_numbers_nan_and_unknown_names_are_refused():
    g = ControlGains.defaults()
    with pytest.raises(ControlParameterError, match='not a number'):
        g.with_updates({'K_R': 'stiff'})
    with pytest.raises(ControlParameterError, match='outside'):
        g.with_updates({'K_R': float('nan')})
    with pytest.raises(ControlParameterError, match='unknown'):
        ControlGains.from_dict({'K_X': 1.0})


def test_updates_make_a_new_instance_and_leave_the_old_one():
    g = ControlGains.defaults()
    h = g.with_updates({'K_R': 4000.0})
    assert h.K_R == 4000.0 and g.K_R == 3800.0


def test_cross_parameter_check_on_retraction():
    with pytest.raises(ControlParameterError, match='leg_retraction'):
        ControlGains.from_dict({'leg_length_touchdown': 0.35, 'leg_retraction': 0.2})


def test_a_push_off_taper_must_start_above_its_end():
    with pytest.raises(ControlParameterError, match=r'liftoff_taper_force = 30\.0 N is not above'):
        ControlGains.from_dict({'liftoff_taper_force': 30.0, 'liftoff_taper_end_force': 30.0})
    off = ControlGains.from_dict({'liftoff_taper_force': 0.0, 'liftoff_taper_end_force': 50.0})
    assert off.liftoff_taper_force == 0.0  # off: the end force is not checked


def test_shipped_parameter_file_matches_the_parameter_table():
    from pathlib import Path

    import yaml

    path = Path(__file__).resolve().parent.parent / 'config' / 'centroidal_controller.yaml'
    params = yaml.safe_load(path.read_text())['centroidal_controller']['ros__parameters']
    for name, spec in PARAMETERS.items():
        assert params[name] == spec.default, name
    ControlGains.from_dict({k: v for k, v in params.items() if k != 'robot'})
