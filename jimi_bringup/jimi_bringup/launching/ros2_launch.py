"""Our YAML descriptions under ``ros2 launch`` (for users with a full ROS 2 install).

``launch/robot.launch.py`` calls :func:`generate_launch_description` with the YAML name. The
YAML is resolved by this package's own resolver (same validation, same defaults, same
substitutions as ``jimi launch``), inside an ``OpaqueFunction`` once ``ros2 launch`` knows the
argument values, and every process becomes a ``launch_ros`` ``Node`` (or an ``ExecuteProcess``
for containers and plain processes); a required one shuts the launch down when it exits.

``launch`` and ``launch_ros`` are imported only inside the functions that build ROS launch
actions: they are not installable from PyPI, and nothing in this workspace imports them.
The pure half, :func:`plan_to_actions`, is tested without them.
"""

from collections.abc import Mapping
from dataclasses import dataclass
import importlib
from typing import Any

from jimi_bringup.launching.description import load_description
from jimi_bringup.launching.errors import LaunchError
from jimi_bringup.launching.packages import find_launch_file
from jimi_bringup.launching.resolve import LaunchPlan, resolve

# A value no user types: the launch argument was not given, our YAML default applies.
UNSET = '__jimi_default__'


@dataclass(frozen=True)
class ActionSpec:
    """What one ROS launch action needs, independent of the ``launch`` package."""

    kind: str  # 'node' (launch_ros Node) or 'execute' (ExecuteProcess)
    label: str
    required: bool
    respawn: bool
    respawn_delay: float  # s
    env: dict[str, str]
    cmd: tuple[str, ...] = ()  # kind 'execute'
    package: str = ''  # kind 'node' ...
    executable: str = ''
    name: str = ''
    namespace: str = '/'
    parameters: tuple[Any, ...] = ()  # file paths (str) then one dict of inline values
    remappings: tuple[tuple[str, str], ...] = ()
    arguments: tuple[str, ...] = ()


def plan_to_actions(plan: LaunchPlan) -> list[ActionSpec]:
    """One ActionSpec per process of ``plan``, in start order."""
    out = []
    for proc in plan.processes:
        common: dict[str, Any] = {
            'label': proc.label,
            'required': proc.required,
            'respawn': proc.respawn,
            'respawn_delay': proc.respawn_delay,
            'env': dict(proc.env),
        }
        if proc.kind == 'node':
            (node,) = proc.nodes
            assert node.executable is not None  # the resolver guarantees it for kind 'node'
            parameters: list[Any] = [str(p) for p in node.param_files]
            if node.inline_params:
                parameters.append(dict(node.inline_params))
            out.append(
                ActionSpec(
                    kind='node',
                    package=node.package,
                    executable=node.executable,
                    name=node.name,
                    namespace=node.namespace,
                    parameters=tuple(parameters),
                    remappings=node.remappings,
                    arguments=node.args,
                    **common,
                )
            )
        else:
            out.append(ActionSpec(kind='execute', cmd=proc.cmd, **common))
    return out


def resolve_for_ros2_launch(name: str, configurations: Mapping[str, str]) -> LaunchPlan:
    """Resolve the YAML ``name`` with the arguments ``ros2 launch`` was given (UNSET: none)."""
    path = find_launch_file(name)
    if path is None:
        raise LaunchError(f'no launch description {name!r} in jimi_bringup/launch')
    desc = load_description(path)
    given = {k: v for k, v in configurations.items() if k in desc.arguments and v != UNSET}
    # launch_ros finds the executables itself (its own ament index): no install check here.
    return resolve(desc, given, check_installed=False)


def generate_launch_description(name: str) -> Any:
    """A ``launch.LaunchDescription`` running the YAML description ``name``."""
    # Imported by name: mypy and pytest never see them (and jimi_bringup/launch/ on PYTHONPATH
    # would otherwise pass for a `launch` namespace package here).
    launch = importlib.import_module('launch')
    launch_actions = importlib.import_module('launch.actions')
    launch_events = importlib.import_module('launch.events')
    launch_ros_actions = importlib.import_module('launch_ros.actions')
    LaunchDescription = launch.LaunchDescription
    DeclareLaunchArgument = launch_actions.DeclareLaunchArgument
    EmitEvent = launch_actions.EmitEvent
    ExecuteProcess = launch_actions.ExecuteProcess
    OpaqueFunction = launch_actions.OpaqueFunction
    Shutdown = launch_events.Shutdown
    Node = launch_ros_actions.Node

    path = find_launch_file(name)
    if path is None:
        raise LaunchError(f'no launch description {name!r} in jimi_bringup/launch')
    desc = load_description(path)

    def build(context: Any) -> list[Any]:
        plan = resolve_for_ros2_launch(name, context.launch_configurations)
        actions = []
        for spec in plan_to_actions(plan):
            on_exit = (
                [EmitEvent(event=Shutdown(reason=f'required process {spec.label} exited'))]
                if spec.required
                else None
            )
            if spec.kind == 'node':
                actions.append(
                    Node(
                        package=spec.package,
                        executable=spec.executable,
                        name=spec.name,
                        namespace=spec.namespace,
                        parameters=list(spec.parameters),
                        remappings=list(spec.remappings),
                        arguments=list(spec.arguments),
                        respawn=spec.respawn,
                        respawn_delay=spec.respawn_delay,
                        additional_env=spec.env,
                        output='screen',
                        on_exit=on_exit,
                    )
                )
            else:
                actions.append(
                    ExecuteProcess(
                        cmd=list(spec.cmd),
                        name=spec.label,
                        respawn=spec.respawn,
                        respawn_delay=spec.respawn_delay,
                        additional_env=spec.env,
                        output='screen',
                        on_exit=on_exit,
                    )
                )
        return actions

    declared = []
    for decl in desc.arguments.values():
        extra = f' (default: {decl.default})' if decl.default is not None else ' (required)'
        if decl.choices:
            extra += f' (choices: {" | ".join(decl.choices)})'
        declared.append(
            DeclareLaunchArgument(
                decl.name, default_value=UNSET, description=decl.description + extra
            )
        )
    return LaunchDescription([*declared, OpaqueFunction(function=build)])
