"""Identification on the robot (robot_sysid): both HypoSEAs loaded by the rigid body, and the
links' masses and inertias, from a harness record and a hopping record of a simulated robot
whose true parameters the identification never saw (HypoSEA values +-30 % off the
description, link masses and inertias +-15 %), read through the boards' and the Vicon's
sensor models."""

import math

import numpy as np
import pytest

from jimi_bringup.sysid_experiments import harness_record, hopping_record, random_truth, write_bag
from jimi_description.params import load_robot
from jimi_estimator import sysid_cli
from jimi_estimator.errors import IdentificationError
from jimi_estimator.robot_sysid import identify_robot


@pytest.fixture(scope='module')
def prior():
    return load_robot('as_built')


def _relative(value, truth):
    return value / truth - 1.0


@pytest.mark.parametrize('seed', [1, 2, 3])
def test_a_robot_it_never_saw_is_identified_from_its_harness_and_hopping_records(prior, seed):
    truth = random_truth(prior, np.random.default_rng(seed))
    harness = harness_record(truth, prior, duration=20.0, seed=seed)
    hopping, hops = hopping_record(truth, prior, duration=8.0, seed=seed + 100)
    assert hops >= 10
    result = identify_robot([harness, hopping], prior)
    assert result.phases['harness'] > 15.0 and result.phases['stance'] > 2.0
    for name in ('hip', 'knee'):
        true_p, est = truth.actuators[name], result.actuators[name]
        for key in ('R_m', 'K_T', 'K_e', 'l_p', 'b_j'):
            assert abs(_relative(est[key], getattr(true_p, key))) < 0.05, (name, key, est[key])
        # the rotor equation in stencil form (_rotor_terms): I_r and L_m within 1.2 % here
        assert abs(_relative(est['I_r'], true_p.I_r)) < 0.05, (name, est['I_r'])
        assert abs(_relative(est['L_m'], true_p.L_m)) < 0.05, (name, est['L_m'])
        # b_r on the current samples (_rotor_damping), clear of the electrical damping
        # K_T^2 / R_m (170 b_r) that its stencil-form column carries: within 1 % here
        assert abs(_relative(est['b_r'], true_p.b_r)) < 0.05, (name, est['b_r'])
        # b_e (0.5 % of its equation): within 5 % or reported as not separated, never
        # written silently
        off = abs(_relative(est['b_e'], true_p.b_e))
        assert off < 0.05 or f'{name}.b_e' in result.unseparated, (name, off)
        assert f'{name}.I_j' in result.unseparated  # lumped into the link it turns with
    for name in ('body', 'thigh', 'shank'):
        link, est = getattr(truth, name), result.links[name]
        assert abs(_relative(est['mass'], link.mass)) < 0.03, (name, est['mass'], link.mass)
        assert abs(_relative(est['inertia'], link.inertia)) < 0.10, (name, est['inertia'])
    fitted = result.link_params(prior)
    assert fitted['body'].a == prior.body.a  # the CoM stays the description's


def test_a_harness_record_alone_leaves_the_torso_unexcited_and_says_so(prior):
    """In the harness the torso hangs on the cord: its mass loads no joint row."""
    truth = random_truth(prior, np.random.default_rng(7))
    result = identify_robot([harness_record(truth, prior, 12.0, seed=7)], prior)
    assert 'body.mass' in result.unseparated and 'excites' in result.unseparated['body.mass']
    kept = result.link_params(prior)
    assert kept['body'].mass == prior.body.mass  # the prior is kept, not a guess
    # the HypoSEAs are still identified from the joint rows, or said not to be
    for name in ('hip', 'knee'):
        p = truth.actuators[name]
        assert result.actuators[name]['R_m'] == pytest.approx(p.R_m, rel=0.05)
        off = abs(result.actuators[name]['K_e'] / p.K_e - 1.0)
        assert off < 0.05 or f'{name}.K_e' in result.unseparated, (name, off)


def test_a_record_without_both_actuators_is_refused_naming_what_is_missing(prior):
    truth = random_truth(prior, np.random.default_rng(8))
    rec = harness_record(truth, prior, 6.0, seed=8)
    only_hip = type(rec)({'hip': rec.actuators['hip']}, rec.base, 'hip only')
    with pytest.raises(
        IdentificationError, match=r"hip only: no state of actuator\(s\) \['knee'\]"
    ):
        identify_robot([only_hip], prior)
    with pytest.raises(IdentificationError, match='no record'):
        identify_robot([], prior)
    assert math.isfinite(rec.base.theta_body[0])


def test_jimi_sysid_identifies_the_robot_from_its_bags_and_params_reloads_it(
    prior, tmp_path, capsys
):
    """Bags of the sysid profile in, one YAML out, which load_robot(params_file) (every
    node's `params:=`) reads back with the identified actuators and links."""
    truth = random_truth(prior, np.random.default_rng(11))
    bags = []
    for label, record in (
        ('harness', harness_record(truth, prior, 16.0, seed=11)),
        ('hopping', hopping_record(truth, prior, 8.0, seed=111)[0]),
    ):
        bags.append(tmp_path / label)
        write_bag(record, prior, bags[-1])
    out, report = tmp_path / 'identified.yaml', tmp_path / 'report.md'
    code = sysid_cli.main(
        [*map(str, bags), '-o', str(out), '--report', str(report), '--no-progress']
    )
    printed = capsys.readouterr()
    assert code == 0, printed.err
    assert 'rigid-body rows: harness' in printed.out and 'links:' in out.read_text()
    loaded = load_robot('as_built', out)
    for name in ('body', 'thigh', 'shank'):
        assert getattr(loaded, name).mass == pytest.approx(getattr(truth, name).mass, rel=0.03)
        assert getattr(loaded, name).a == getattr(prior, name).a
    result_text = report.read_text()
    assert '## Links' in result_text and '| about the foot: pitch |' in result_text
    for name in ('hip', 'knee'):
        got, true_p, prior_p = loaded.actuators[name], truth.actuators[name], prior.actuators[name]
        assert got.K_T == pytest.approx(true_p.K_T, rel=0.05)
        assert got.I_j == prior_p.I_j  # lumped into the link: the prior is kept
        # a value the records do not separate is the prior's, and a warning said so
        if f'{name}: b_r = ' in printed.err:
            assert got.b_r == prior_p.b_r
        else:
            assert got.b_r == pytest.approx(true_p.b_r, rel=0.05)


def test_jimi_sysid_says_which_load_needs_what(prior, tmp_path, capsys):
    truth = random_truth(prior, np.random.default_rng(12))
    record = harness_record(truth, prior, 6.0, seed=12)
    bag = tmp_path / 'harness'
    write_bag(record, prior, bag)
    out = str(tmp_path / 'p.yaml')
    assert sysid_cli.main([str(bag), str(bag), '--load', 'bench', '-o', out]) == 1
    assert '2 bags: a bench identification takes one' in capsys.readouterr().err
    assert sysid_cli.main([str(bag), '--load-mgl', '3.0', '-o', out, '--load', 'robot']) == 1
    assert '--load-inertia and --load-mgl are for a bench' in capsys.readouterr().err
