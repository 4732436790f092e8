"""The YAML launch description format: loading and schema validation (nothing is resolved here).

A description file (``jimi_bringup/launch/*.yaml``)::

    description: one line shown by --show-args
    arguments:                       # name -> declaration (order kept)
      source:
        default: sim_udp             # omitted: the argument must be given
        choices: [sim_udp, sim, hardware]
        description: where the sensor data comes from
    actions:                         # run in order; each item has exactly one action key
      - node:
          package: jimi_sim          # required
          executable: simulator      # required unless the node only runs composed (plugin)
          name: simulator            # ROS node name (default: the executable)
          namespace: ''              # relative to the enclosing groups
          plugin: jimi_sim.simulator_node:SimulatorNode   # Node class, for composition
          parameters:                # files (paths) and inline mappings, in order
            - $(find-pkg-share jimi_bringup)/config/sim.yaml
            - {rate: 1000.0}
          remappings: {joint_states: sim/joint_states}
          args: [--verbose]          # extra command-line arguments before --ros-args
          env: {RCUTILS_LOGGING_SEVERITY: DEBUG}
          respawn: false
          respawn_delay: 1.0         # s, wait before restarting
          respawn_max_retries: -1    # -1: unlimited
          required: false            # when it dies the whole launch shuts down, exit 1
          sigint_timeout: 5.0        # s before SIGTERM at shutdown (then as long before SIGKILL)
          if: $(var record)          # condition (also `unless:`), on every action kind
      - group: {namespace: ns, if: ..., actions: [...]}
      - include: {file: $(dirname)/other.yaml, arguments: {source: sim}}
      - container: {name: robot_container, compose: $(var compose), nodes: [{node: ...}]}
                                     # threads: N > 0 = N-thread executor, 0 = JIMI_EXECUTOR
                                     # lanes: false = every callback in the publishing call
      - process:                     # a plain (non-ROS-argument) process, e.g. a bag recorder
          name: recorder             # required: the output prefix
          package: jimi_bringup      # with executable: found like a node's; else cmd[0] on PATH
          executable: jimi
          cmd: [bag, record, -o, $(var bag)]   # items that resolve to '' are dropped
          # and env, respawn, respawn_delay, respawn_max_retries, required, sigint_timeout, if

Every string value may carry ``$(...)`` substitutions (see substitutions.py). Unknown keys,
wrong types and missing required keys raise DescriptionError naming file and place.
"""

from dataclasses import dataclass, field
import difflib
from pathlib import Path
from typing import Any

import yaml

from jimi_bringup.launching.errors import DescriptionError
from jimi_bringup.launching.substitutions import has_substitution
from jimi_bringup.launching.yaml_io import load_yaml

Scalar = str | bool | int | float

_TOP_KEYS = ('description', 'arguments', 'actions')
_ARG_KEYS = ('default', 'choices', 'description')
_CONDITION_KEYS = ('if', 'unless')
_NODE_KEYS = (
    'package',
    'executable',
    'name',
    'namespace',
    'plugin',
    'parameters',
    'remappings',
    'args',
    'env',
    'respawn',
    'respawn_delay',
    'respawn_max_retries',
    'required',
    'sigint_timeout',
    *_CONDITION_KEYS,
)
_GROUP_KEYS = ('namespace', 'actions', *_CONDITION_KEYS)
_INCLUDE_KEYS = ('file', 'arguments', *_CONDITION_KEYS)
_PROCESS_KEYS = (
    'name',
    'package',
    'executable',
    'cmd',
    'env',
    'respawn',
    'respawn_delay',
    'respawn_max_retries',
    'required',
    'sigint_timeout',
    *_CONDITION_KEYS,
)
_CONTAINER_KEYS = (
    'name',
    'namespace',
    'compose',
    'intra_process',
    'lanes',
    'threads',
    'nodes',
    'respawn',
    'respawn_delay',
    'respawn_max_retries',
    'required',
    'sigint_timeout',
    *_CONDITION_KEYS,
)
ACTION_KINDS = ('node', 'group', 'include', 'container', 'process')


@dataclass(frozen=True)
class Condition:
    """``if:`` / ``unless:`` of an action: raw values, evaluated at resolution."""

    if_: Scalar | None = None
    unless: Scalar | None = None


@dataclass(frozen=True)
class ArgumentDecl:
    """A declared launch argument."""

    name: str
    default: str | None
    choices: tuple[str, ...] | None
    description: str


@dataclass(frozen=True)
class NodeDecl:
    """A node action, values raw (substitutions not yet evaluated)."""

    where: str
    package: str
    executable: str | None
    name: str | None
    namespace: str
    plugin: str | None
    parameters: tuple[str | dict[str, Any], ...]
    remappings: tuple[tuple[str, str], ...]
    args: tuple[str, ...]
    env: tuple[tuple[str, str], ...]
    respawn: Scalar
    respawn_delay: Scalar
    respawn_max_retries: Scalar
    required: Scalar
    sigint_timeout: Scalar
    condition: Condition


@dataclass(frozen=True)
class GroupDecl:
    """A group: a namespace and a condition shared by its actions."""

    where: str
    namespace: str
    actions: tuple['Action', ...]
    condition: Condition


@dataclass(frozen=True)
class IncludeDecl:
    """Another description, with argument values for it."""

    where: str
    file: str
    arguments: tuple[tuple[str, str], ...]
    condition: Condition


@dataclass(frozen=True)
class ContainerDecl:
    """Nodes to run in one process (MultiThreadedExecutor) when ``compose`` is true."""

    where: str
    name: str
    namespace: str
    compose: Scalar
    intra_process: Scalar
    lanes: Scalar
    threads: Scalar
    nodes: tuple[NodeDecl, ...]
    respawn: Scalar
    respawn_delay: Scalar
    respawn_max_retries: Scalar
    required: Scalar
    sigint_timeout: Scalar
    condition: Condition


@dataclass(frozen=True)
class ProcessDecl:
    """A plain process: no ``--ros-args`` are added to its command line."""

    where: str
    name: str
    package: str | None
    executable: str | None
    cmd: tuple[str, ...]
    env: tuple[tuple[str, str], ...]
    respawn: Scalar
    respawn_delay: Scalar
    respawn_max_retries: Scalar
    required: Scalar
    sigint_timeout: Scalar
    condition: Condition


Action = NodeDecl | GroupDecl | IncludeDecl | ContainerDecl | ProcessDecl


@dataclass(frozen=True)
class Description:
    """One loaded description file."""

    path: Path
    description: str
    arguments: dict[str, ArgumentDecl] = field(default_factory=dict)
    actions: tuple[Action, ...] = ()


def _scalar_str(value: Any, where: str) -> str:
    """YAML scalars as launch strings: booleans are ``true``/``false``."""
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, str | int | float):
        return str(value)
    raise DescriptionError(f'{where}: expected a scalar (text or number), got {value!r}')


def _check_keys(
    mapping: Any, allowed: tuple[str, ...], required: tuple[str, ...], where: str
) -> dict[str, Any]:
    if not isinstance(mapping, dict):
        raise DescriptionError(f'{where}: expected a mapping, got {type(mapping).__name__}')
    for key in mapping:
        if key not in allowed:
            close = difflib.get_close_matches(str(key), allowed, n=1)
            hint = f' (did you mean {close[0]!r}?)' if close else ''
            raise DescriptionError(
                f'{where}: unknown key {key!r}{hint}; allowed keys: {", ".join(allowed)}'
            )
    for key in required:
        if key not in mapping or mapping[key] is None:
            raise DescriptionError(f'{where}: missing required key {key!r}')
    return mapping


def _opt_scalar(mapping: dict[str, Any], key: str, default: Scalar, where: str) -> Scalar:
    value = mapping.get(key, default)
    if value is None:
        return default
    if not isinstance(value, str | bool | int | float):
        raise DescriptionError(f'{where}.{key}: expected a scalar, got {value!r}')
    return value


def _opt_str(mapping: dict[str, Any], key: str, where: str) -> str | None:
    value = mapping.get(key)
    if value is None:
        return None
    return _scalar_str(value, f'{where}.{key}')


def _condition(mapping: dict[str, Any], where: str) -> Condition:
    if 'if' in mapping and 'unless' in mapping:
        raise DescriptionError(f'{where}: give `if:` or `unless:`, not both')
    for key in _CONDITION_KEYS:
        value = mapping.get(key)
        if value is not None and not isinstance(value, str | bool | int):
            raise DescriptionError(f'{where}.{key}: expected true/false or a substitution')
    return Condition(if_=mapping.get('if'), unless=mapping.get('unless'))


def _pairs(value: Any, where: str) -> tuple[tuple[str, str], ...]:
    """A mapping ``{a: b}`` or a list of ``[a, b]`` / ``{from: a, to: b}`` as pairs."""
    if value is None:
        return ()
    if isinstance(value, dict):
        return tuple(
            (_scalar_str(k, where), _scalar_str(v, f'{where}.{k}')) for k, v in value.items()
        )
    if isinstance(value, list):
        pairs = []
        for i, item in enumerate(value):
            w = f'{where}[{i}]'
            if isinstance(item, list) and len(item) == 2:
                pairs.append((_scalar_str(item[0], w), _scalar_str(item[1], w)))
            elif isinstance(item, dict):
                _check_keys(item, ('from', 'to'), ('from', 'to'), w)
                pairs.append((_scalar_str(item['from'], w), _scalar_str(item['to'], w)))
            else:
                raise DescriptionError(f'{w}: expected [from, to] or {{from: .., to: ..}}')
        return tuple(pairs)
    raise DescriptionError(f'{where}: expected a mapping or a list of pairs, got {value!r}')


def _parameters(value: Any, where: str) -> tuple[str | dict[str, Any], ...]:
    if value is None:
        return ()
    if isinstance(value, str | dict):
        value = [value]
    if not isinstance(value, list):
        raise DescriptionError(f'{where}: expected a list of files and mappings')
    out: list[str | dict[str, Any]] = []
    for i, item in enumerate(value):
        if isinstance(item, dict):
            out.append(item)
        elif isinstance(item, str):
            out.append(item)
        else:
            raise DescriptionError(
                f'{where}[{i}]: expected a parameter file path or a mapping, got {item!r}'
            )
    return tuple(out)


def _args(value: Any, where: str) -> tuple[str, ...]:
    if value is None:
        return ()
    if isinstance(value, str):
        import shlex

        return tuple(shlex.split(value))
    if isinstance(value, list):
        return tuple(_scalar_str(v, f'{where}[{i}]') for i, v in enumerate(value))
    raise DescriptionError(f'{where}: expected a list of strings or one string')


def _node(raw: Any, where: str) -> NodeDecl:
    m = _check_keys(raw, _NODE_KEYS, ('package',), where)
    if m.get('executable') is None and m.get('plugin') is None:
        raise DescriptionError(f'{where}: give `executable:` (or `plugin:` for composed nodes)')
    return NodeDecl(
        where=where,
        package=_scalar_str(m['package'], f'{where}.package'),
        executable=_opt_str(m, 'executable', where),
        name=_opt_str(m, 'name', where),
        namespace=_opt_str(m, 'namespace', where) or '',
        plugin=_opt_str(m, 'plugin', where),
        parameters=_parameters(m.get('parameters'), f'{where}.parameters'),
        remappings=_pairs(m.get('remappings'), f'{where}.remappings'),
        args=_args(m.get('args'), f'{where}.args'),
        env=_pairs(m.get('env'), f'{where}.env'),
        respawn=_opt_scalar(m, 'respawn', False, where),
        respawn_delay=_opt_scalar(m, 'respawn_delay', 1.0, where),
        respawn_max_retries=_opt_scalar(m, 'respawn_max_retries', -1, where),
        required=_opt_scalar(m, 'required', False, where),
        sigint_timeout=_opt_scalar(m, 'sigint_timeout', 5.0, where),
        condition=_condition(m, where),
    )


def _actions(raw: Any, where: str) -> tuple[Action, ...]:
    if raw is None:
        return ()
    if not isinstance(raw, list):
        raise DescriptionError(f'{where}: expected a list of actions')
    out: list[Action] = []
    for i, item in enumerate(raw):
        w = f'{where}[{i}]'
        if not isinstance(item, dict) or len(item) != 1:
            raise DescriptionError(
                f'{w}: each action is a mapping with exactly one of: {", ".join(ACTION_KINDS)}'
            )
        kind, body = next(iter(item.items()))
        w = f'{w}.{kind}'
        if kind == 'node':
            out.append(_node(body, w))
        elif kind == 'group':
            m = _check_keys(body, _GROUP_KEYS, ('actions',), w)
            out.append(
                GroupDecl(
                    where=w,
                    namespace=_opt_str(m, 'namespace', w) or '',
                    actions=_actions(m['actions'], f'{w}.actions'),
                    condition=_condition(m, w),
                )
            )
        elif kind == 'include':
            m = _check_keys(body, _INCLUDE_KEYS, ('file',), w)
            out.append(
                IncludeDecl(
                    where=w,
                    file=_scalar_str(m['file'], f'{w}.file'),
                    arguments=_pairs(m.get('arguments'), f'{w}.arguments'),
                    condition=_condition(m, w),
                )
            )
        elif kind == 'container':
            m = _check_keys(body, _CONTAINER_KEYS, ('name', 'nodes'), w)
            nodes_raw = m['nodes']
            if not isinstance(nodes_raw, list) or not nodes_raw:
                raise DescriptionError(f'{w}.nodes: expected a non-empty list of `- node:`')
            nodes = []
            for j, n in enumerate(nodes_raw):
                wj = f'{w}.nodes[{j}]'
                if not isinstance(n, dict) or list(n) != ['node']:
                    raise DescriptionError(f'{wj}: expected `- node: {{...}}`')
                nodes.append(_node(n['node'], f'{wj}.node'))
            out.append(
                ContainerDecl(
                    where=w,
                    name=_scalar_str(m['name'], f'{w}.name'),
                    namespace=_opt_str(m, 'namespace', w) or '',
                    compose=_opt_scalar(m, 'compose', True, w),
                    intra_process=_opt_scalar(m, 'intra_process', True, w),
                    lanes=_opt_scalar(m, 'lanes', True, w),
                    threads=_opt_scalar(m, 'threads', 0, w),
                    nodes=tuple(nodes),
                    respawn=_opt_scalar(m, 'respawn', False, w),
                    respawn_delay=_opt_scalar(m, 'respawn_delay', 1.0, w),
                    respawn_max_retries=_opt_scalar(m, 'respawn_max_retries', -1, w),
                    required=_opt_scalar(m, 'required', False, w),
                    sigint_timeout=_opt_scalar(m, 'sigint_timeout', 5.0, w),
                    condition=_condition(m, w),
                )
            )
        elif kind == 'process':
            m = _check_keys(body, _PROCESS_KEYS, ('name',), w)
            if (m.get('package') is None) != (m.get('executable') is None):
                raise DescriptionError(f'{w}: give both `package:` and `executable:`, or neither')
            cmd = _args(m.get('cmd'), f'{w}.cmd')
            if m.get('executable') is None and not cmd:
                raise DescriptionError(f'{w}: give `cmd:` (or `package:` + `executable:`)')
            out.append(
                ProcessDecl(
                    where=w,
                    name=_scalar_str(m['name'], f'{w}.name'),
                    package=_opt_str(m, 'package', w),
                    executable=_opt_str(m, 'executable', w),
                    cmd=cmd,
                    env=_pairs(m.get('env'), f'{w}.env'),
                    respawn=_opt_scalar(m, 'respawn', False, w),
                    respawn_delay=_opt_scalar(m, 'respawn_delay', 1.0, w),
                    respawn_max_retries=_opt_scalar(m, 'respawn_max_retries', -1, w),
                    required=_opt_scalar(m, 'required', False, w),
                    sigint_timeout=_opt_scalar(m, 'sigint_timeout', 5.0, w),
                    condition=_condition(m, w),
                )
            )
        else:
            close = difflib.get_close_matches(str(kind), ACTION_KINDS, n=1)
            hint = f' (did you mean {close[0]!r}?)' if close else ''
            raise DescriptionError(
                f'{where}[{i}]: unknown action {kind!r}{hint}; '
                f'allowed actions: {", ".join(ACTION_KINDS)}'
            )
    return tuple(out)


def _arguments(raw: Any, where: str) -> dict[str, ArgumentDecl]:
    if raw is None:
        return {}
    if not isinstance(raw, dict):
        raise DescriptionError(f'{where}: expected a mapping name -> declaration')
    out: dict[str, ArgumentDecl] = {}
    for name, body in raw.items():
        w = f'{where}.{name}'
        if not isinstance(name, str) or not name.replace('_', '').isalnum():
            raise DescriptionError(f'{w}: argument names are letters, digits and _')
        m = _check_keys(body if body is not None else {}, _ARG_KEYS, (), w)
        default = m.get('default')
        choices_raw = m.get('choices')
        choices: tuple[str, ...] | None = None
        if choices_raw is not None:
            if not isinstance(choices_raw, list) or not choices_raw:
                raise DescriptionError(f'{w}.choices: expected a non-empty list')
            choices = tuple(_scalar_str(c, f'{w}.choices') for c in choices_raw)
        default_str = None if default is None else _scalar_str(default, f'{w}.default')
        if (
            choices is not None
            and default_str is not None
            and not has_substitution(default_str)  # checked once resolved
            and default_str not in choices
        ):
            raise DescriptionError(
                f'{w}.default: {default_str!r} is not one of its choices {list(choices)}'
            )
        out[name] = ArgumentDecl(
            name=name,
            default=default_str,
            choices=choices,
            description=_opt_str(m, 'description', w) or '',
        )
    return out


def parse_description(data: Any, path: Path) -> Description:
    """Validate the parsed YAML ``data`` of file ``path`` into a Description."""
    where = str(path)
    if data is None:
        data = {}
    m = _check_keys(data, _TOP_KEYS, (), where)
    return Description(
        path=path,
        description=_opt_str(m, 'description', where) or '',
        arguments=_arguments(m.get('arguments'), f'{where}: arguments'),
        actions=_actions(m.get('actions'), f'{where}: actions'),
    )


def load_description(path: Path) -> Description:
    """Read and validate one description file."""
    try:
        text = path.read_text(encoding='utf-8')
    except OSError as exc:
        raise DescriptionError(f'cannot read launch description {path}: {exc.strerror}') from None
    try:
        data = load_yaml(text)
    except yaml.YAMLError as exc:
        raise DescriptionError(f'{path}: not valid YAML: {exc}') from None
    return parse_description(data, path)
