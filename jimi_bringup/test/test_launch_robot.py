"""The shipped robot launch file (launch/robot.launch.yaml) resolved for every source, and the
shipped parameter files (config/*.yaml): the sim/hardware swap changes only the sensor side.
"""

import argparse
import json
from pathlib import Path
import re

import pytest
import yaml

from jimi_bringup.cli import verb_launch
from jimi_bringup.launching.description import load_description
from jimi_bringup.launching.errors import ArgumentError, ResolutionError
from jimi_bringup.launching.packages import find_launch_file
from jimi_bringup.launching.resolve import LaunchPlan, ProcessSpec, resolve

BRINGUP = Path(__file__).resolve().parents[1]
CORE = ['hyposea_estimator', 'robot_state_estimator', 'centroidal_controller',
        'hyposea_torque_controller']  # fmt: skip
SENSORS = {
    'sim_udp': ['board_emulator', 'motor_board_driver', 'vicon_bridge'],
    'sim': ['simulator'],
    'hardware': ['motor_board_driver', 'vicon_bridge'],
}


def plan_for(check_installed: bool = False, **arguments: str) -> LaunchPlan:
    """The plan with a process per node (compose:=false) unless compose:= is given."""
    path = find_launch_file('robot')
    assert path is not None and path.parent == BRINGUP / 'launch'
    arguments.setdefault('compose', 'false')
    return resolve(load_description(path), arguments, check_installed=check_installed)


def by_label(plan: LaunchPlan) -> dict[str, ProcessSpec]:
    return {p.label: p for p in plan.processes}


def params(proc: ProcessSpec) -> dict[str, str]:
    cmd = list(proc.cmd)
    return dict(cmd[i + 1].split(':=', 1) for i, a in enumerate(cmd) if a == '-p')


def param_files(proc: ProcessSpec) -> list[str]:
    cmd = list(proc.cmd)
    return [cmd[i + 1] for i, a in enumerate(cmd) if a == '--params-file']


@pytest.mark.parametrize('source', ['sim_udp', 'sim', 'hardware'])
def test_each_source_starts_its_sensor_side_then_the_same_core(source: str) -> None:
    plan = plan_for(source=source)
    assert [p.label for p in plan.processes] == SENSORS[source] + CORE
    assert all(p.kind == 'node' for p in plan.processes)
    procs = by_label(plan)
    # Only the topic-level simulator publishes /clock: sim time for source:=sim only.
    sim_time = 'true' if source == 'sim' else 'false'
    robot = 'as_built' if source == 'hardware' else 'design'
    for name in CORE + [n for n in SENSORS[source] if n != 'simulator']:
        assert params(procs[name])['use_sim_time'] == sim_time, name
    for name in CORE:
        assert params(procs[name])['robot'] == robot
    if 'simulator' in procs:
        assert params(procs['simulator']) == {
            'use_sim_time': 'false',  # the simulator is the clock
            'robot': 'design',
            'ground_truth_state': 'false',
            'start_paused': 'false',
            'lockstep': 'false',  # lockstep:=true waits for the graph's answers
        }
    if 'motor_board_driver' in procs:
        driver = params(procs['motor_board_driver'])
        assert driver['robot_description'] == robot
        # Emulated boards need seconds to come up beside the driver; real ones are on already.
        assert driver['configure_timeout'] == ('30.0' if source == 'sim_udp' else '3.0')
        boards = driver['boards_file']
        assert boards.endswith('boards.yaml' if source == 'hardware' else 'boards_sim.yaml')
        assert Path(boards).is_file()
    if 'board_emulator' in procs:
        assert params(procs['board_emulator'])['boards_file'] == driver['boards_file']


def test_core_is_identical_for_every_source() -> None:
    cores = {}
    for source in SENSORS:
        procs = by_label(plan_for(source=source, use_sim_time='true', robot='design'))
        cores[source] = [procs[name].cmd for name in CORE]
    assert cores['sim_udp'] == cores['sim'] == cores['hardware']


def test_required_and_respawn_policy() -> None:
    procs = by_label(plan_for(source='sim_udp'))
    required = [n for n in CORE if n != 'robot_state_estimator']
    assert all(procs[n].required for n in ['board_emulator', 'motor_board_driver', *required])
    assert by_label(plan_for(source='sim'))['simulator'].required
    # stateless or safely lost for a moment (the controller goes safe on a stale state)
    for name in ('vicon_bridge', 'robot_state_estimator'):
        assert procs[name].respawn and not procs[name].required, name


@pytest.mark.parametrize('source', ['sim_udp', 'sim', 'hardware'])
def test_by_default_the_hardware_side_graph_is_one_container(source: str) -> None:
    # The default layout (compose:=true): driver, bridge, estimators and controllers in ONE
    # process, the container jimi_robot that robot.launch.yaml and
    # estimation_control.launch.yaml both name (their nodes are merged), with the
    # intra-process bus.
    path = find_launch_file('robot')
    assert path is not None
    plan = resolve(load_description(path), {'source': source})
    sensors = {'sim_udp': ['board_emulator'], 'sim': ['simulator'], 'hardware': []}[source]
    assert [p.label for p in plan.processes] == [*sensors, 'jimi_robot']
    robot = by_label(plan)['jimi_robot']
    assert robot.kind == 'container' and robot.required
    composed = [n for n in SENSORS[source] if n not in sensors] + CORE
    assert [n.name for n in robot.nodes] == composed
    assert all(n.plugin is not None and ':' in n.plugin for n in robot.nodes)
    spec = json.loads(robot.cmd[-1])
    assert spec['name'] == 'jimi_robot' and spec['intra_process'] is True
    assert [e['name'] for e in spec['nodes']] == composed
    controller = next(n for n in robot.nodes if n.name == 'centroidal_controller')
    assert dict(controller.inline_params)['trigger'] == 'state'  # stepped at each robot_state
    checked = resolve(load_description(path), {'source': source}, check_installed=True)
    assert not [p for p in checked.problems if 'module of' in p]


def test_overrides_file_follows_the_shipped_file_for_every_node(tmp_path: Path) -> None:
    override = tmp_path / 'tuned.yaml'
    override.write_text('/**/centroidal_controller:\n  ros__parameters:\n    K_cP: 60.0\n')
    plan = plan_for(source='sim_udp', overrides=str(override))
    for proc in plan.processes:
        files = param_files(proc)
        assert len(files) == 2 and files[1] == str(override.resolve()), proc.label
        assert Path(files[0]).parent == BRINGUP / 'config'


def test_params_is_the_identified_actuator_file_of_the_estimator(tmp_path: Path) -> None:
    identified = tmp_path / 'identified.yaml'
    identified.write_text('actuators: {}\n')
    procs = by_label(plan_for(source='sim', params=str(identified)))
    assert params(procs['hyposea_estimator'])['params_file'] == str(identified)
    assert params(by_label(plan_for(source='sim'))['hyposea_estimator'])['params_file'] == "''"


def test_record_starts_the_recorder_first_and_namespace_moves_the_graph() -> None:
    plan = plan_for(source='sim', record='true', bag='runs/x', namespace='jimi')
    recorder = plan.processes[0]
    assert recorder.label == 'recorder' and recorder.kind == 'process' and recorder.required
    assert list(recorder.cmd[1:]) == [
        'bag', 'record', '--profile', 'all', '-o', 'runs/x', '--use-sim-time=true'
    ]  # fmt: skip
    assert Path(recorder.cmd[0]).name == 'jimi'
    assert {n.fqn for p in plan.processes for n in p.nodes} == {
        f'/jimi/{n}' for n in ['simulator', *CORE]
    }
    hw = plan_for(source='hardware', record='true', bag='runs/y')
    assert hw.processes[0].cmd[-1] == '--use-sim-time=false'


def test_foxglove_option_adds_the_bridge_last() -> None:
    plan = plan_for(source='sim', foxglove='true', foxglove_port='9000')
    bridge = plan.processes[-1]
    assert bridge.label == 'foxglove_bridge'
    assert params(bridge) == {'port': '9000', 'use_sim_time': 'true', 'robot': 'design'}
    from jimi_bringup.launching.foxglove_bridge import PARAMETERS

    assert set(params(bridge)) - {'use_sim_time'} <= set(PARAMETERS)
    assert plan_for(source='hardware', foxglove='true').processes[-1].label == 'foxglove_bridge'


def test_bad_source_and_missing_files_are_refused() -> None:
    with pytest.raises(
        ArgumentError,
        match=r"source:='typo' is not allowed; choices: "
        r'sim_udp \| sim \| hardware',
    ):
        plan_for(source='typo')
    with pytest.raises(ResolutionError, match=r"parameter file '/nonexistent/p.yaml' does not"):
        plan_for(overrides='/nonexistent/p.yaml')


def cli(*argv: str) -> int:
    parser = argparse.ArgumentParser()
    verb_launch.add_arguments(parser)
    return verb_launch.run(parser.parse_args(list(argv)))


def test_cli_dry_run_show_args_and_errors(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli('robot', 'source:=sim', '--dry-run') == 0
    out = capsys.readouterr().out
    assert re.search(r'\[1\] simulator: node, required', out)
    assert '__node:=centroidal_controller' in out
    assert cli('robot', '--show-args') == 0
    assert 'choices: sim_udp | sim | hardware' in capsys.readouterr().out
    assert cli('robot', 'source:=typo') == 2
    assert 'choices: sim_udp | sim | hardware' in capsys.readouterr().err
    assert cli('no_such_launch') == 2
    err = capsys.readouterr().err
    assert 'no launch file' in err and 'robot' in err


def test_cli_refuses_to_launch_with_missing_executables(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / 'x.launch.yaml'
    path.write_text('launch:\n  - node: {pkg: jimi_bringup, exec: not_an_exe}\n')
    assert cli(str(path)) == 2
    err = capsys.readouterr().err
    assert 'nothing was started' in err and "'not_an_exe'" in err


# -- shipped parameter files ---------------------------------------------------------------

CONFIGS = sorted((BRINGUP / 'config').glob('*.yaml'))
LAUNCHED = set(CORE) | {n for names in SENSORS.values() for n in names} | {'sysid_exciter'}


@pytest.mark.parametrize('path', CONFIGS, ids=lambda p: p.name)
def test_config_files_are_ros_parameter_files_for_launched_nodes(path: Path) -> None:
    data = yaml.safe_load(path.read_text())
    assert isinstance(data, dict) and data
    for key, section in data.items():
        assert key.startswith('/**/') and key[4:] in LAUNCHED, key
        assert set(section) == {'ros__parameters'} and section['ros__parameters']


@pytest.mark.parametrize('path', CONFIGS, ids=lambda p: p.name)
def test_every_config_key_has_its_meaning_unit_and_default_beside_it(path: Path) -> None:
    for line in path.read_text().splitlines():
        m = re.match(r'^ {4}(\w+):\s*(\S.*)$', line)
        if m is None:
            continue
        value, _, comment = m.group(2).partition('#')
        assert comment.strip(), f'{path.name}: {m.group(1)} has no comment'
        default = re.search(r'\[([^\]]*)\]\s*(\(.*\))?\s*$', comment)
        assert default is not None, f'{path.name}: {m.group(1)}: no [default] in {comment!r}'
        assert yaml.safe_load(value) == yaml.safe_load(default.group(1)), m.group(1)


def declared_parameters(node_name: str) -> dict[str, object]:
    """Name -> default of what the real node declares (its parameter table, or the node)."""
    if node_name in ('simulator', 'board_emulator'):
        from jimi_sim.settings import PARAMETERS

        table = dict(PARAMETERS)
        if node_name == 'board_emulator':
            from jimi_sim.settings import EMULATOR_PARAMETERS

            table.update(EMULATOR_PARAMETERS)
        return {k: v[0] for k, v in table.items()}
    if node_name in ('motor_board_driver', 'vicon_bridge'):
        from jimi_driver.node_params import DRIVER_PARAMS, VICON_PARAMS

        table = DRIVER_PARAMS if node_name == 'motor_board_driver' else VICON_PARAMS
        return {k: v[0] for k, v in table.items()}
    import importlib

    import rclpy
    from rclpy.context import Context

    plugin = {
        'hyposea_estimator': 'jimi_estimator.hyposea_estimator_node:HypoSeaEstimatorNode',
        'robot_state_estimator': 'jimi_estimator.robot_state_estimator_node:'
        'RobotStateEstimatorNode',
        'centroidal_controller': 'jimi_control.centroidal_controller_node:'
        'CentroidalControllerNode',
        'hyposea_torque_controller': 'jimi_control.hyposea_torque_controller_node:'
        'HypoSeaTorqueControllerNode',
        'sysid_exciter': 'jimi_control.sysid_exciter_node:SysIdExciterNode',
    }[node_name]
    module, cls = plugin.split(':')
    context = Context()
    rclpy.init(context=context)
    try:
        node = getattr(importlib.import_module(module), cls)(context=context)
        values = {name: p.value for name, p in node._parameters.items()}
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
    return values


@pytest.mark.parametrize('path', CONFIGS, ids=lambda p: p.name)
def test_config_keys_are_declared_by_the_nodes_with_the_same_type(
    path: Path, ros_domain_id: int
) -> None:
    for key, section in yaml.safe_load(path.read_text()).items():
        node_name = key[4:]
        try:
            declared = declared_parameters(node_name)
        except ImportError as exc:
            pytest.skip(f'{node_name} not importable yet: {exc}')
        for name, value in section['ros__parameters'].items():
            assert name in declared, f'{path.name}: {node_name} declares no {name!r}'
            default = declared[name]
            # rclpy refuses an int for a double parameter (and the reverse) at start-up.
            assert type(value) is type(default), (
                f'{path.name}: {node_name}.{name} = {value!r} ({type(value).__name__}) but the '
                f'node declares {default!r} ({type(default).__name__})'
            )


def test_inline_parameters_of_the_robot_launch_file_are_declared_by_the_nodes(
    ros_domain_id: int,
) -> None:
    inline: dict[str, set[str]] = {}
    for source in SENSORS:
        for proc in plan_for(source=source).processes:
            (node,) = proc.nodes
            inline.setdefault(node.name, set()).update(k for k, _ in node.inline_params)
    for node_name, names in inline.items():
        try:
            declared = declared_parameters(node_name)
        except ImportError as exc:
            pytest.skip(f'{node_name} not importable yet: {exc}')
        missing = names - set(declared) - {'use_sim_time'}  # rclpy declares use_sim_time
        assert not missing, f'robot.launch.yaml passes {node_name} undeclared {sorted(missing)}'


def test_ground_truth_replaces_the_state_estimator_under_sim_only() -> None:
    procs = by_label(plan_for(source='sim', ground_truth='true'))
    assert 'robot_state_estimator' not in procs
    assert params(procs['simulator'])['ground_truth_state'] == 'true'
    # Without the topic-level simulator nobody else would publish robot_state: no effect.
    assert 'robot_state_estimator' in by_label(plan_for(source='sim_udp', ground_truth='true'))


@pytest.mark.parametrize('source', ['sim', 'sim_udp'])
def test_arm_starts_arm_robot_last_and_pauses_the_simulator_until_then(source: str) -> None:
    plan = plan_for(source=source, arm='true', namespace='jimi')
    last = plan.processes[-1]
    assert last.label == 'jimi/arm_robot' and not last.required and not last.respawn
    assert last.nodes[0].namespace == '/jimi'  # its relative service names follow the graph
    # the simulated robot waits frozen until armed, whether in lockstep or in real time
    assert params(last)['unpause_simulator'] == 'true'
    simulated = 'jimi/simulator' if source == 'sim' else 'jimi/board_emulator'
    assert params(by_label(plan)[simulated])['start_paused'] == 'true'
    assert params(by_label(plan_for(source='sim'))['simulator'])['start_paused'] == 'false'


def test_cli_options_may_follow_the_launch_arguments(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert cli('robot', 'source:=hardware', '--dry-run', '--color', 'never') == 0
    out = capsys.readouterr().out
    assert '# arguments: source:=hardware' in out and 'motor_board_driver' in out
    assert cli('robot', '--dry-run', 'source:=sim') == 0
    assert 'motor_board_driver' not in capsys.readouterr().out
    assert cli('robot', 'source:=sim', '--color') == 2
    assert '--color needs a value' in capsys.readouterr().err


NO_OVERRIDES = BRINGUP / 'config' / 'overrides' / 'none.yaml'  # the default: sets nothing
OVERRIDES = sorted(set((BRINGUP / 'config' / 'overrides').glob('*.yaml')) - {NO_OVERRIDES})


@pytest.mark.parametrize('path', OVERRIDES, ids=lambda p: p.name)
def test_shipped_overrides_set_declared_parameters_with_their_type(
    path: Path, ros_domain_id: int
) -> None:
    for key, section in yaml.safe_load(path.read_text()).items():
        assert key.startswith('/**/') and key[4:] in LAUNCHED, key
        declared = declared_parameters(key[4:])
        for name, value in section['ros__parameters'].items():
            assert name in declared, f'{path.name}: {key[4:]} declares no {name!r}'
            assert type(value) is type(declared[name]), f'{path.name}: {name} = {value!r}'


def test_the_default_overrides_file_sets_nothing() -> None:
    assert yaml.safe_load(NO_OVERRIDES.read_text()) == {'/**': {'ros__parameters': {}}}
    plan = plan_for(source='sim')
    assert all(param_files(p)[-1] == str(NO_OVERRIDES.resolve()) for p in plan.processes)


def test_hyposea_gait_overrides_are_the_in_process_sea_gains() -> None:
    # The gait that hops 112 of 112 hops in-process (docs/CONTROL.md) is the one users launch.
    from jimi_control.gains import SEA_GAINS

    data = yaml.safe_load((BRINGUP / 'config' / 'overrides' / 'hyposea_gait.yaml').read_text())
    assert data['/**/centroidal_controller']['ros__parameters'] == SEA_GAINS


def test_harness_excitation_overrides_are_the_simulated_experiments_amplitude() -> None:
    """The identification acceptance (sysid_experiments) excites as the shipped file does."""
    from jimi_bringup.sysid_experiments import HARNESS_AMPLITUDE

    path = BRINGUP / 'config' / 'overrides' / 'harness_excitation.yaml'
    exciter = yaml.safe_load(path.read_text())['/**/sysid_exciter']['ros__parameters']
    assert exciter['amplitude'] == list(HARNESS_AMPLITUDE)


@pytest.mark.parametrize('lockstep', ['false', 'true'])
def test_realtime_priorities_are_jimi_common_s_and_off_under_lockstep(lockstep: str) -> None:
    from jimi_common import realtime as rt

    def priority(proc: ProcessSpec) -> int:
        return int(dict(proc.env).get(rt.ENV_PRIORITY, '0'))

    for source, device, expected in (
        ('sim_udp', 'board_emulator', rt.DEVICE_PRIORITY),
        ('sim', 'simulator', rt.SIMULATOR_PRIORITY),
    ):
        procs = by_label(plan_for(source=source, compose='true', record='true', lockstep=lockstep))
        on = lockstep == 'false'
        assert priority(procs[device]) == (expected if on else 0)
        assert priority(procs['jimi_robot']) == (rt.GRAPH_PRIORITY if on else 0)
        assert priority(procs['recorder']) == (rt.RECORDER_PRIORITY if on else 0)
    off = by_label(plan_for(source='sim_udp', compose='true', realtime='false'))
    assert all(priority(p) == 0 for p in off.values())
