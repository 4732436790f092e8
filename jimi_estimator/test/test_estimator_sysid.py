"""System identification: bag round trip, CLI, and the issue-5 acceptance on a simulated bag."""

from pathlib import Path

import numpy as np
import pytest
import yaml

from jimi_description.params import load_robot, robot_from_dict
from jimi_estimator import sysid_cli
from jimi_estimator.bag_io import StateSample, read_actuator_states, write_actuator_bag
from jimi_estimator.errors import BagError, IdentificationError
from jimi_estimator.filters import FilterConfig, HypoSeaFilter, Measurement
from jimi_estimator.make_dataset import TRUE_DEVIATION, make_dataset, true_params
from jimi_estimator.simulate import SensorNoise, simulate
from jimi_estimator.sysid import BenchLoad, identify

PRIOR = load_robot('as_built').actuators['knee']


def test_bag_write_read_round_trip(tmp_path):
    rng = np.random.default_rng(0)
    rows = [
        StateSample(100.0 + k * 1e-3, k, *rng.normal(size=5), 42.0, 0.1)
        for k in range(50)
        if k != 7
    ]
    assert write_actuator_bag(tmp_path / 'b', {'knee': rows}) == 49
    rec = read_actuator_states(tmp_path / 'b')['knee']
    np.testing.assert_allclose(rec.t, [r.t for r in rows], atol=1e-9)
    np.testing.assert_array_equal(rec.rotor_angle, [r.rotor_angle for r in rows])
    np.testing.assert_array_equal(rec.motor_current, [r.motor_current for r in rows])
    np.testing.assert_allclose(rec.applied_voltage, [0.1 * 42.0] * 49)
    assert np.all(np.isnan(rec.rotor_velocity))
    assert 7 not in rec.sequence
    with pytest.raises(BagError, match='no jimi_msgs/msg/ActuatorState topic for actuator'):
        read_actuator_states(tmp_path / 'b', 'hip')
    with pytest.raises(BagError, match='exists'):
        write_actuator_bag(tmp_path / 'b', {'knee': rows})


def test_identification_refuses_unexciting_data():
    t = np.arange(3000) * 1e-3
    z = np.zeros_like(t)
    with pytest.raises(IdentificationError, match='rank'):
        identify(t, z, z, z, z, PRIOR)
    with pytest.raises(IdentificationError, match='at least 2000'):
        identify(t[:100], z[:100], z[:100], z[:100], z[:100], PRIOR)


def test_short_bench_run_recovers_the_spring_and_motor_constants():
    truth = true_params(PRIOR)
    r = simulate(truth, 12.0, 'bench', seed=4, noise=SensorNoise(loss=0.05))
    k = r.received
    res = identify(
        r.stamp[k],
        r.meas_theta_r[k],
        r.meas_theta_e[k],
        r.meas_current[k],
        r.meas_voltage[k],
        PRIOR,
        load=BenchLoad(0.05, 2.0),
    )
    for name in ('R_m', 'K_T', 'K_e', 'l_p'):
        assert res.estimates[name] == pytest.approx(TRUE_DEVIATION[name], rel=0.05), name
    assert res.params(PRIOR).R_m == res.estimates['R_m']
    assert res.poor_fits() == []
    # without the bench load the data cannot be explained: refused, or flagged, never silent
    try:
        wrong = identify(
            r.stamp[k],
            r.meas_theta_r[k],
            r.meas_theta_e[k],
            r.meas_current[k],
            r.meas_voltage[k],
            PRIOR,
        )
    except IdentificationError:
        return
    assert wrong.poor_fits()


def test_cli_writes_yaml_report_and_plots_from_a_short_bag(tmp_path, capsys):
    bag = tmp_path / 'short'
    make_dataset(bag, duration=8.0, seed=5, scenario='bench')
    out, report = tmp_path / 'p.yaml', tmp_path / 'r.md'
    code = sysid_cli.main(
        [
            str(bag),
            '-o',
            str(out),
            '--report',
            str(report),
            '--actuator',
            'knee',
            '--no-progress',
            '--load-inertia',
            '0.05',
            '--load-mgl',
            '2.0',
        ]
    )
    assert code == 0
    text = report.read_text()
    assert '| R_m [ohm] |' in text and 'mean unmodelled' in text and 'RTS-smoothed' in text
    assert (tmp_path / 'r_knee_residuals.png').stat().st_size > 10_000
    section = yaml.safe_load(out.read_text())['actuators']['knee']
    assert set(section) >= {'R_m', 'K_T', 'K_e', 'l_p', 'version', 'G_er'}
    assert 'identified, +-' in out.read_text()
    assert 'sysid: wrote' in capsys.readouterr().out


def test_cli_reports_a_missing_bag(tmp_path, capsys):
    code = sysid_cli.main(
        [str(tmp_path / 'nope'), '-o', str(tmp_path / 'p.yaml'), '--no-progress']
    )
    assert code == 1
    assert 'bag not found' in capsys.readouterr().err


@pytest.mark.slow
def test_acceptance_sysid_ekf_and_power_balance(tmp_path: Path, capsys):
    """Identification acceptance: 60 s simulated bag (noise, quantization, 5 % loss, true
    parameters unlike the YAML) -> `jimi sysid` -> R_m, K_T, K_e, l_p, b_r, b_j within 5 %, I_r
    within 10 %; then the EKF with the identified parameters over 30 s of hopping: joint-torque RMS
    < 1 N m and mean unmodelled power within 2 % of the mean electrical power
    (bench/estimator_acceptance.py prints the same for 60 s of hopping)."""
    bag = tmp_path / 'bench'
    make_dataset(bag, duration=60.0, seed=3, scenario='bench')
    out = tmp_path / 'params.yaml'
    known_load = ['--no-progress', '--load-inertia', '0.05', '--load-mgl', '2.0']
    code = sysid_cli.main([str(bag), '-o', str(out), *known_load, '--write-unseparated'])
    assert code == 0
    warned = capsys.readouterr().err
    # the dampers move with the smoothing cut-off: said, and written only when asked
    assert 'b_r = ' in warned and 'written anyway' in warned and 'K_e = ' not in warned
    cautious = tmp_path / 'cautious.yaml'
    assert sysid_cli.main([str(bag), '-o', str(cautious), *known_load]) == 0
    kept = yaml.safe_load(cautious.read_text())['actuators']['knee']
    assert (
        kept['b_r'] == PRIOR.b_r
        and 'b_r: 0.0002  # [N m s/rad] prior kept' in cautious.read_text()
    )
    assert kept['K_e'] == yaml.safe_load(out.read_text())['actuators']['knee']['K_e']
    raw = yaml.safe_load(out.read_text())
    base = yaml.safe_load(Path(load_robot.__globals__['config_path']('as_built')).read_text())
    base['actuators'] = raw['actuators'] | {'hip': raw['actuators']['knee']}
    ident = robot_from_dict(base).actuators['knee']  # the YAML loads as a robot description
    for name in ('R_m', 'K_T', 'K_e', 'l_p', 'b_r', 'b_j'):
        assert getattr(ident, name) == pytest.approx(TRUE_DEVIATION[name], rel=0.05), name
    assert ident.I_r == pytest.approx(TRUE_DEVIATION['I_r'], rel=0.10)

    truth = true_params(PRIOR)
    hop = simulate(truth, 30.0, 'hopping', seed=8, noise=SensorNoise(loss=0.05))
    f = HypoSeaFilter(ident, FilterConfig(kind='ekf'))
    err, p_el, p_un = [], [], []
    for k in np.flatnonzero(hop.received):
        e = f.step(
            Measurement(
                hop.stamp[k],
                hop.meas_current[k],
                hop.meas_theta_r[k],
                hop.meas_theta_e[k],
                hop.meas_voltage[k],
            )
        )
        if k > 500 and e.power is not None:
            err.append(e.joint_torque - hop.joint_torque[k])
            p_el.append(e.power.electrical)
            p_un.append(e.power.unmodelled)
    assert np.sqrt(np.mean(np.square(err))) < 1.0
    assert abs(np.mean(p_un)) < 0.02 * abs(np.mean(p_el))


def test_identified_yaml_merges_over_the_description_and_is_validated(tmp_path):
    from jimi_estimator.errors import EstimatorParameterError
    from jimi_estimator.params_io import load_actuators

    good = tmp_path / 'p.yaml'
    good.write_text('actuators:\n  knee:\n    R_m: 3.1\n    K_e: 41000.0\n')
    acts = load_actuators('as_built', good)
    assert acts['knee'].R_m == 3.1 and acts['knee'].K_e == 41000.0
    assert acts['hip'].R_m == PRIOR.R_m  # untouched
    bad = tmp_path / 'bad.yaml'
    bad.write_text('actuators:\n  knee:\n    R_m: -1.0\n')
    with pytest.raises(EstimatorParameterError, match=r'R_m = -1.0 is out of range'):
        load_actuators('as_built', bad)
    empty = tmp_path / 'e.yaml'
    empty.write_text('x: 1\n')
    with pytest.raises(EstimatorParameterError, match='no "actuators:" mapping'):
        load_actuators('as_built', empty)


def test_a_record_that_excites_nothing_is_refused_saying_what_it_lacks():
    """A standing robot (encoder and sensor noise only): no value, and the reason."""
    rng = np.random.default_rng(1)
    t = np.arange(5000) * 1e-3
    lsb = 2 * np.pi / 8192  # one encoder count [rad]
    theta_r = np.round(rng.normal(0.0, 2 * lsb, t.size) / lsb) * lsb
    theta_e = np.round(rng.normal(0.0, lsb, t.size) / lsb) * lsb
    current, voltage = rng.normal(0.0, 0.05, t.size), rng.normal(0.0, 0.05, t.size)
    with pytest.raises(
        IdentificationError, match=r'spring deflection 5\.\d mrad.*does not excite'
    ):
        identify(t, theta_r, theta_e, current, voltage, PRIOR)


def _random_bench_record(seed: int) -> tuple:
    """Parameters +-30 % off the prior, a random pendulum, 12 s of the bench scenario."""
    import dataclasses

    from jimi_description.params import PHI_NAMES
    from jimi_estimator.simulate import Load

    rng = np.random.default_rng(seed)
    scale = {k: rng.uniform(0.7, 1.3) for k in PHI_NAMES}
    truth = dataclasses.replace(PRIOR, **{k: getattr(PRIOR, k) * s for k, s in scale.items()})
    load = Load(inertia=rng.uniform(0.01, 0.2), mgl=rng.uniform(0.5, 5.0))
    r = simulate(truth, 12.0, 'bench', seed=10, load=load)
    k = r.received
    signals = (r.stamp[k], r.meas_theta_r[k], r.meas_theta_e[k], r.meas_current[k])
    return truth, load, (*signals, r.meas_voltage[k])


def test_parameters_the_record_cannot_separate_are_named_and_keep_the_prior(tmp_path):
    """Small spring deflections (0.4 rad here) hide the cubic spring term: K_e and l_p come out
    8 % off and are flagged, with the dampers; what is not flagged is within 5 %."""
    truth, load, signals = _random_bench_record(0)
    res = identify(*signals, PRIOR, load=BenchLoad(load.inertia, load.mgl))
    assert {'K_e', 'l_p', 'b_e'} <= set(res.unseparated)
    assert 'not excited' in res.unseparated['K_e']
    assert abs(res.estimates['K_e'] / truth.K_e - 1) > 0.05  # what the flag protects from
    trusted = [k for k in res.estimates if k not in res.unseparated]
    assert {'R_m', 'K_T'} <= set(trusted)
    for k in trusted:
        assert res.estimates[k] == pytest.approx(getattr(truth, k), rel=0.05), k
    kept = res.params(PRIOR)
    assert kept.K_e == PRIOR.K_e and kept.R_m == res.estimates['R_m']
    assert res.params(PRIOR, unseparated=True).K_e == res.estimates['K_e']
