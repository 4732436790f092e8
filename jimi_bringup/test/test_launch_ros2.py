"""The ros2-launch bridge (launch/*.launch.py): same plan as `jimi launch`, as launch_ros actions.

`launch` / `launch_ros` are not installable here, so the test gives them stand-ins that record
what they are built with; the point is the mapping from our plan, not ROS launch itself.
"""

from pathlib import Path
import runpy
import sys
import types
from typing import Any

import pytest

from jimi_bringup.launching import ros2_launch
from jimi_bringup.launching.errors import ArgumentError
from jimi_bringup.launching.ros2_launch import UNSET, plan_to_actions, resolve_for_ros2_launch

BRINGUP = Path(__file__).resolve().parents[1]


class Recorded:
    """A stand-in launch class: keeps its args and kwargs."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        self.args = args
        self.kwargs = kwargs


class Context:
    def __init__(self, configurations: dict[str, str]) -> None:
        self.launch_configurations = configurations


@pytest.fixture
def fake_launch(monkeypatch: pytest.MonkeyPatch) -> None:
    modules = {
        'launch': {'LaunchDescription': Recorded},
        'launch.actions': {
            name: type(name, (Recorded,), {})
            for name in ('DeclareLaunchArgument', 'EmitEvent', 'ExecuteProcess', 'OpaqueFunction')
        },
        'launch.events': {'Shutdown': type('Shutdown', (Recorded,), {})},
        'launch_ros': {},
        'launch_ros.actions': {'Node': type('Node', (Recorded,), {})},
    }
    for name, attrs in modules.items():
        module = types.ModuleType(name)
        for key, value in attrs.items():
            setattr(module, key, value)
        monkeypatch.setitem(sys.modules, name, module)


def test_nothing_imports_launch_at_import_time() -> None:
    assert 'launch_ros' not in sys.modules  # importing ros2_launch did not pull it in
    source = Path(ros2_launch.__file__).read_text()
    assert '\nimport launch' not in source and '\nfrom launch' not in source


def test_plan_to_actions_keeps_parameters_order_and_policies() -> None:
    plan = resolve_for_ros2_launch('robot', {'source': 'sim_udp', 'compose': 'false'})
    actions = plan_to_actions(plan)
    assert [a.label for a in actions] == [p.label for p in plan.processes]
    driver = next(a for a in actions if a.label == 'motor_board_driver')
    assert driver.kind == 'node' and driver.required and driver.package == 'jimi_driver'
    assert driver.parameters[0] == str(BRINGUP / 'config' / 'driver.yaml')
    assert driver.parameters[-1]['use_sim_time'] is False  # board_emulator: wall clock
    assert driver.parameters[-1]['boards_file'].endswith('boards_sim.yaml')
    bridge = next(a for a in actions if a.label == 'vicon_bridge')
    assert bridge.respawn and bridge.respawn_delay == 1.0


def test_composed_core_becomes_one_execute_process() -> None:
    plan = resolve_for_ros2_launch('robot', {'source': 'sim', 'compose': 'true'})
    kinds = [(a.label, a.kind) for a in plan_to_actions(plan)]
    assert kinds == [('simulator', 'node'), ('jimi_robot', 'execute')]
    default = resolve_for_ros2_launch('robot', {'source': 'sim_udp', 'compose': UNSET})
    assert [(a.label, a.kind) for a in plan_to_actions(default)] == [
        ('board_emulator', 'node'), ('jimi_robot', 'execute'),
    ]  # fmt: skip


def test_arguments_are_validated_like_jimi_launch() -> None:
    with pytest.raises(ArgumentError, match='choices: sim_udp'):
        resolve_for_ros2_launch('robot', {'source': 'typo'})


@pytest.mark.usefixtures('fake_launch')
def test_robot_launch_py_builds_declarations_and_nodes() -> None:
    module = runpy.run_path(str(BRINGUP / 'launch' / 'robot.launch.py'))
    description = module['generate_launch_description']()
    declared, opaque = description.args[0][:-1], description.args[0][-1]
    names = [d.args[0] for d in declared]
    assert names[0] == 'source' and 'params' in names and 'compose' in names
    assert all(d.kwargs['default_value'] == UNSET for d in declared)
    assert 'choices: sim_udp | sim | hardware' in declared[0].kwargs['description']
    actions = opaque.kwargs['function'](Context({'source': 'hardware', 'compose': 'false'}))
    nodes = [a for a in actions if type(a).__name__ == 'Node']
    assert [n.kwargs['name'] for n in nodes] == [
        'motor_board_driver', 'vicon_bridge', 'hyposea_estimator', 'robot_state_estimator',
        'centroidal_controller', 'hyposea_torque_controller',
    ]  # fmt: skip
    driver = nodes[0]
    assert driver.kwargs['on_exit'] is not None  # required: shuts the launch down
    assert nodes[1].kwargs['on_exit'] is None and nodes[1].kwargs['respawn'] is True
    assert driver.kwargs['parameters'][-1]['use_sim_time'] is False
