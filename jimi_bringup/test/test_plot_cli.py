"""``jimi plot`` on bags: dashboard, series, CSV, --list, and clear errors (exit codes)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from rosbags.typesys import get_types_from_msg

from jimi_bringup.bag.typestore import workspace_typestore
from jimi_bringup.cli.main import main
from jimi_bringup.plotting.csvio import read_csv
from jimi_bringup.plotting.synthetic import Signals, write_synthetic_bag


@pytest.fixture(scope='module')
def bag(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Signals]:
    path = tmp_path_factory.mktemp('cli') / 'bag'
    return path, write_synthetic_bag(path, duration=0.4)


def test_dashboard_writes_png_and_summary(
    bag: tuple[Path, Signals], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    png, summary = tmp_path / 'dash.png', tmp_path / 'summary.json'
    csv = tmp_path / 'dash.csv'
    code = main(
        ['plot', '--bag', str(bag[0]), '--dashboard', '-o', str(png), '--summary-json',
         str(summary), '--no-progress', '--csv', str(csv)]
    )  # fmt: skip
    assert code == 0
    exported = {s.name: s for s in read_csv(csv)}
    assert 'energies/E' in exported and 'com_torque/dL_c/dt' in exported
    assert not any(name.startswith('velocity_torque/') for name in exported)  # x-y panels
    knee = exported['joint_angles/theta_k']
    np.testing.assert_allclose(knee.values, bag[1].joint('knee', knee.t)[0], atol=1e-12)
    assert png.read_bytes()[:4] == b'\x89PNG'
    data = json.loads(summary.read_text())
    assert data['panels'] == 16 and data['empty_panels'] == {} and data['missing_topics'] == []
    assert data['messages']['actuators/knee/state'] == 160
    out = capsys.readouterr().out
    assert f'wrote {png}: 16 panels' in out
    assert 'samples inside the motor diamonds: knee ' in out


def test_dashboard_of_a_partial_bag_reports_the_empty_panels(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / 'bag'
    write_synthetic_bag(path, duration=0.2, topics=['robot_state', 'controller/status'])
    assert main(['plot', '--bag', str(path), '--dashboard', '-o', str(tmp_path / 'd.png')]) == 0
    out = capsys.readouterr().out
    assert 'empty panel rotor_angles: no data: actuators/knee/state, actuators/hip/state' in out
    assert 'missing topics: ' in out and 'actuators/knee/estimate' in out
    assert 'joint_torque_command' not in out  # commands came from controller/status


def test_series_to_png_and_csv(bag: tuple[Path, Signals], tmp_path: Path) -> None:
    sig = bag[1]
    csv, png = tmp_path / 's.csv', tmp_path / 's.png'
    code = main(
        ['plot', '--bag', str(bag[0]), 'robot_state/knee_angle', 'controller/status/sigma',
         '-o', str(png), '--csv', str(csv), '--subplots']
    )  # fmt: skip
    assert code == 0 and png.stat().st_size > 0
    knee, sigma = read_csv(csv)
    assert (knee.name, sigma.name) == ('robot_state/knee_angle', 'controller/status/sigma')
    np.testing.assert_allclose(knee.values, sig.joint('knee', knee.t)[0], atol=1e-12)
    assert len(sigma) == 40
    assert main(['plot', '--bag', str(bag[0]), 'robot_state/knee_angle', '--csv', str(csv),
                 '--max-rate', '50']) == 0  # fmt: skip
    (knee,) = read_csv(csv)
    assert len(knee) == 20  # 0.4 s at 50 Hz


def test_list_shows_numeric_fields(
    bag: tuple[Path, Signals], capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(['plot', '--bag', str(bag[0]), '--list']) == 0
    out = capsys.readouterr().out
    assert '/actuators/hip/state [jimi_msgs/msg/ActuatorState] 160 msgs' in out
    assert '  joint_torque_command/torque.<i>' in out
    assert 'actuators/hip/state/name' not in out


@pytest.mark.parametrize(
    ('argv', 'message'),
    [
        (['--bag', '{tmp}/nope', '-o', 'x.png', 'robot_state/knee_angle'], 'no such file'),
        (['--bag', '{bag}', '-o', '{tmp}/x.png', 'robot_state/kne'], 'did you mean'),
        (['--bag', '{bag}', '-o', '{tmp}/x.png'], 'no series selected'),
        (['--bag', '{bag}', 'robot_state/knee_angle'], 'nothing to write'),
        (['--bag', '{bag}', '--dashboard'], '--dashboard needs -o'),
        (['--dashboard', '-o', 'x.png'], 'need --bag'),
        (['--bag', '{bag}', '--dashboard', '-o', 'x.png', 'robot_state/x'], 'takes no topic'),
        (['--bag', '{bag}', '--dashboard', '-o', 'x.png', '--robot', 'nope'], 'unknown robot'),
    ],
)
def test_errors_are_clear_and_non_zero(
    bag: tuple[Path, Signals],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    argv: list[str],
    message: str,
) -> None:
    args = [a.format(tmp=tmp_path, bag=bag[0]) for a in argv]
    assert main(['plot', *args]) != 0
    err = capsys.readouterr().err
    assert err.startswith('jimi plot: error: ') and message in err
    assert 'Traceback' not in err


def test_dashboard_warns_when_the_simulator_disagrees_on_energies(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    store = workspace_typestore()
    source = Path(__file__).resolve().parents[2] / 'jimi_msgs' / 'msg'
    for name in ('SimEnergy', 'ContactEvent'):  # until jimi_msgs is rebuilt with them
        if f'jimi_msgs/msg/{name}' not in store.fielddefs:
            text = (source / f'{name}.msg').read_text()
            store.register(get_types_from_msg(text, f'jimi_msgs/msg/{name}'))
    path = tmp_path / 'bag'
    # The synthetic simulator claims T + V = 60 J: far from the design robot's energies.
    write_synthetic_bag(path, duration=0.2, sim_truth=True, store=store)
    assert main(['plot', '--bag', str(path), '--dashboard', '-o', str(tmp_path / 'd.png')]) == 0
    assert 'warning: link energies differ from the simulator' in capsys.readouterr().err
