"""ROS 2 YAML launch files (``*.launch.yaml``): loading and schema checks, nothing resolved.

The format is launch_yaml's, with launch's and launch_ros's entities, so that the same file
runs under ``ros2 launch`` on a full ROS 2 install and under ``jimi launch`` here::

    launch:
      - arg: {name: source, default: sim_udp, description: where data comes from,
              choice: [{value: sim_udp}, {value: sim}, {value: hardware}]}
      - let: {name: use_sim_time, value: "$(equals $(var source) sim)"}
      - executable: {cmd: "$(exec-in-pkg jimi jimi_bringup) bag record -o runs/x", name: recorder}
      - group:
          if: "$(var sim)"
          children:
            - push-ros-namespace: {namespace: robot}
            - node:
                pkg: jimi_sim
                exec: simulator
                name: simulator
                param:
                  - {from: "$(find-pkg-share jimi_bringup)/config/simulator.yaml"}
                  - {name: use_sim_time, value: false}
                remap: [{from: joint_states, to: sim/joint_states}]
                respawn: 'false'           # launch_yaml: text, not a YAML boolean
                respawn_delay: 1.0         # [s] a float
                on_exit: shutdown          # the whole launch stops when it exits
                sigterm_timeout: 5.0       # [s] after SIGINT before SIGTERM at shutdown
      - include:
          file: "$(dirname)/estimation_control.launch.yaml"
          arg: [{name: state_estimator, value: 'true'}]

Attribute types follow launch_yaml, which does not coerce: text attributes (``respawn``,
``if``, ...) must be YAML strings, ``respawn_delay``/``sigterm_timeout`` floats,
``respawn_max_retries`` an integer. A file this module accepts is therefore one ``ros2 launch``
accepts. Composition is not an entity of its own: see resolve.py (the ``jimi_container``
launch configuration). Unknown entities or attributes and wrong types raise DescriptionError
naming the file, the place and what is allowed.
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
SUFFIX = '.launch.yaml'

_CONDITION = ('if', 'unless')
# launch's ExecuteProcess attributes (shared by `executable` and `node`) that the suite runs.
_PROCESS_COMMON = (
    'name',
    'env',
    'respawn',
    'respawn_delay',
    'respawn_max_retries',
    'on_exit',
    'sigterm_timeout',
    'sigkill_timeout',
    'output',
    'emulate_tty',
    *_CONDITION,
)
_NODE_KEYS = ('pkg', 'exec', 'namespace', 'param', 'remap', 'args', 'ros_args', *_PROCESS_COMMON)
_EXECUTABLE_KEYS = ('cmd', *_PROCESS_COMMON)
_GROUP_KEYS = ('children', 'scoped', 'forwarding', *_CONDITION)
_INCLUDE_KEYS = ('file', 'arg', *_CONDITION)
_ARG_KEYS = ('name', 'default', 'description', 'choice')
_LET_KEYS = ('name', 'value', *_CONDITION)
_PUSH_NS_KEYS = ('namespace', *_CONDITION)
ENTITIES = ('arg', 'let', 'node', 'executable', 'group', 'include', 'push-ros-namespace')
_ALIASES = {'push_ros_namespace': 'push-ros-namespace'}
_OUTPUTS = ('screen', 'log', 'both', 'own_log')


@dataclass(frozen=True)
class Condition:
    """``if:`` / ``unless:`` of an entity: raw text, evaluated at resolution."""

    if_: str | None = None
    unless: str | None = None


@dataclass(frozen=True)
class ArgumentDecl:
    """An ``arg``: a launch argument of the file."""

    name: str
    default: str | None
    choices: tuple[str, ...] | None
    description: str


@dataclass(frozen=True)
class ProcessOptions:
    """What launch's ExecuteProcess says about the life of a process (raw values)."""

    env: tuple[tuple[str, str], ...] = ()
    respawn: str = 'false'
    respawn_delay: Scalar = 0.0  # [s]
    respawn_max_retries: int = -1  # -1: unlimited
    required: bool = False  # on_exit: shutdown
    sigterm_timeout: Scalar = 5.0  # [s] after SIGINT, before SIGTERM (as long to SIGKILL)


@dataclass(frozen=True)
class NodeDecl:
    """A launch_ros ``node``, values raw (substitutions not yet evaluated)."""

    where: str
    package: str
    executable: str
    name: str | None
    namespace: str
    parameters: tuple[str | dict[str, Any], ...]  # files (``from``) and inline mappings
    remappings: tuple[tuple[str, str], ...]
    args: str
    ros_args: str
    process: ProcessOptions
    condition: Condition


@dataclass(frozen=True)
class ProcessDecl:
    """An ``executable``: a plain process (no ``--ros-args`` added)."""

    where: str
    name: str | None
    cmd: str
    process: ProcessOptions
    condition: Condition


@dataclass(frozen=True)
class GroupDecl:
    """A ``group``: its children share a condition; scoped, lets and namespaces stay inside."""

    where: str
    actions: tuple['Action', ...]
    scoped: bool
    forwarding: bool
    condition: Condition


@dataclass(frozen=True)
class IncludeDecl:
    """Another launch file, with argument values for it."""

    where: str
    file: str
    arguments: tuple[tuple[str, str], ...]
    condition: Condition


@dataclass(frozen=True)
class LetDecl:
    """A ``let``: a launch configuration set for the entities after it."""

    where: str
    name: str
    value: str
    condition: Condition


@dataclass(frozen=True)
class PushNamespaceDecl:
    """``push-ros-namespace``: the namespace of the nodes after it (in its group)."""

    where: str
    namespace: str
    condition: Condition


Action = NodeDecl | ProcessDecl | GroupDecl | IncludeDecl | LetDecl | PushNamespaceDecl


@dataclass(frozen=True)
class Description:
    """One loaded launch file."""

    path: Path
    description: str  # the file's first comment line (what --show-args prints)
    arguments: dict[str, ArgumentDecl] = field(default_factory=dict)
    actions: tuple[Action, ...] = ()


# ---------------------------------------------------------------------------- attributes
def _keys(body: Any, allowed: tuple[str, ...], required: tuple[str, ...], where: str) -> dict:
    if not isinstance(body, dict):
        raise DescriptionError(f'{where}: expected a mapping, got {type(body).__name__}')
    for key in body:
        if key not in allowed:
            close = difflib.get_close_matches(str(key), allowed, n=1)
            hint = f' (did you mean {close[0]!r}?)' if close else ''
            raise DescriptionError(
                f'{where}: unknown attribute {key!r}{hint}; allowed: {", ".join(allowed)}'
            )
    for key in required:
        if body.get(key) is None:
            raise DescriptionError(f'{where}: missing required attribute {key!r}')
    return body


def _text(body: dict, key: str, where: str, default: str | None = None) -> str | None:
    """A text attribute: launch_yaml takes YAML strings only (quote 'true', '1.0')."""
    value = body.get(key)
    if value is None:
        return default
    if not isinstance(value, str):
        raise DescriptionError(
            f'{where}.{key}: {value!r} must be text (a YAML string: quote it, e.g. '
            f"'{str(value).lower() if isinstance(value, bool) else value}')"
        )
    return value


def _float(body: dict, key: str, where: str, default: float) -> Scalar:
    value = body.get(key)
    if value is None:
        return default
    if isinstance(value, bool) or not isinstance(value, float | str):
        raise DescriptionError(f'{where}.{key}: {value!r} must be a float (e.g. 1.0) or text')
    return value


def _int(body: dict, key: str, where: str, default: int) -> int:
    value = body.get(key)
    if value is None:
        return default
    if isinstance(value, bool) or not isinstance(value, int):
        raise DescriptionError(f'{where}.{key}: {value!r} must be an integer')
    return value


def _entities(body: dict, key: str, where: str) -> list[dict]:
    """A list-of-mappings attribute (``param``, ``remap``, ``env``, ``arg``, ``choice``)."""
    value = body.get(key)
    if value is None:
        return []
    if not isinstance(value, list) or not all(isinstance(v, dict) for v in value) or not value:
        raise DescriptionError(f'{where}.{key}: expected a non-empty list of mappings')
    return value


def _name_values(body: dict, key: str, where: str) -> tuple[tuple[str, str], ...]:
    out = []
    for i, item in enumerate(_entities(body, key, where)):
        w = f'{where}.{key}[{i}]'
        _keys(item, ('name', 'value'), ('name', 'value'), w)
        out.append((_text(item, 'name', w) or '', _text(item, 'value', w) or ''))
    return tuple(out)


def _condition(body: dict, where: str) -> Condition:
    if 'if' in body and 'unless' in body:
        raise DescriptionError(f'{where}: give `if` or `unless`, not both')
    return Condition(if_=_text(body, 'if', where), unless=_text(body, 'unless', where))


def _process_options(body: dict, where: str) -> ProcessOptions:
    on_exit = _text(body, 'on_exit', where)
    if on_exit not in (None, 'shutdown'):
        raise DescriptionError(f'{where}.on_exit: {on_exit!r}; allowed: shutdown')
    output = _text(body, 'output', where)
    if output is not None and not has_substitution(output) and output not in _OUTPUTS:
        raise DescriptionError(f'{where}.output: {output!r}; allowed: {", ".join(_OUTPUTS)}')
    if body.get('emulate_tty') is not None and not isinstance(body['emulate_tty'], bool):
        raise DescriptionError(f'{where}.emulate_tty: must be true or false')
    _float(body, 'sigkill_timeout', where, 5.0)  # checked; the manager waits sigterm_timeout
    return ProcessOptions(
        env=_name_values(body, 'env', where),
        respawn=_text(body, 'respawn', where, 'false') or 'false',
        respawn_delay=_float(body, 'respawn_delay', where, 0.0),
        respawn_max_retries=_int(body, 'respawn_max_retries', where, -1),
        required=on_exit == 'shutdown',
        sigterm_timeout=_float(body, 'sigterm_timeout', where, 5.0),
    )


def _parameters(body: dict, where: str) -> tuple[str | dict[str, Any], ...]:
    """``param``: ``{from: FILE}`` or ``{name: N, value: V}`` / ``{name: N, param: [...]}``."""
    out: list[str | dict[str, Any]] = []
    for i, item in enumerate(_entities(body, 'param', where)):
        w = f'{where}.param[{i}]'
        if 'from' in item:
            _keys(item, ('from', 'allow_substs'), ('from',), w)
            out.append(_text(item, 'from', w) or '')
        else:
            out.append(_nested_parameter(item, w))
    return tuple(out)


def _nested_parameter(item: dict, where: str) -> dict[str, Any]:
    _keys(item, ('name', 'value', 'param', 'type'), ('name',), where)
    name = _text(item, 'name', where) or ''
    if ('value' in item) == ('param' in item):
        raise DescriptionError(f'{where}: give `value` or nested `param`, one of them')
    if 'param' in item:
        inner: dict[str, Any] = {}
        for j, child in enumerate(_entities(item, 'param', where)):
            inner.update(_nested_parameter(child, f'{where}.param[{j}]'))
        return {name: inner}
    return {name: item['value']}


def _remappings(body: dict, where: str) -> tuple[tuple[str, str], ...]:
    out = []
    for i, item in enumerate(_entities(body, 'remap', where)):
        w = f'{where}.remap[{i}]'
        _keys(item, ('from', 'to'), ('from', 'to'), w)
        out.append((_text(item, 'from', w) or '', _text(item, 'to', w) or ''))
    return tuple(out)


# ---------------------------------------------------------------------------- entities
def _node(body: Any, where: str) -> NodeDecl:
    m = _keys(body, _NODE_KEYS, ('pkg', 'exec'), where)
    return NodeDecl(
        where=where,
        package=_text(m, 'pkg', where) or '',
        executable=_text(m, 'exec', where) or '',
        name=_text(m, 'name', where),
        namespace=_text(m, 'namespace', where, '') or '',
        parameters=_parameters(m, where),
        remappings=_remappings(m, where),
        args=_text(m, 'args', where, '') or '',
        ros_args=_text(m, 'ros_args', where, '') or '',
        process=_process_options(m, where),
        condition=_condition(m, where),
    )


def _executable(body: Any, where: str) -> ProcessDecl:
    m = _keys(body, _EXECUTABLE_KEYS, ('cmd',), where)
    return ProcessDecl(
        where=where,
        name=_text(m, 'name', where),
        cmd=_text(m, 'cmd', where) or '',
        process=_process_options(m, where),
        condition=_condition(m, where),
    )


def _group(body: Any, where: str) -> GroupDecl:
    if isinstance(body, list):  # launch_yaml: a group may be its children list itself
        body = {'children': body}
    m = _keys(body, _GROUP_KEYS, ('children',), where)
    for key in ('scoped', 'forwarding'):
        if m.get(key) is not None and not isinstance(m[key], bool):
            raise DescriptionError(f'{where}.{key}: must be true or false')
    actions, arguments = _actions(m['children'], f'{where}.children')
    if arguments:
        raise DescriptionError(
            f'{where}: `arg` {", ".join(arguments)} inside a group; declare launch arguments '
            'at the top level of the file'
        )
    return GroupDecl(
        where=where,
        actions=actions,
        scoped=m.get('scoped', True),
        forwarding=m.get('forwarding', True),
        condition=_condition(m, where),
    )


def _include(body: Any, where: str) -> IncludeDecl:
    m = _keys(body, _INCLUDE_KEYS, ('file',), where)
    return IncludeDecl(
        where=where,
        file=_text(m, 'file', where) or '',
        arguments=_name_values(m, 'arg', where),
        condition=_condition(m, where),
    )


def _argument(body: Any, where: str) -> ArgumentDecl:
    m = _keys(body, _ARG_KEYS, ('name',), where)
    name = _text(m, 'name', where) or ''
    if not name.replace('_', '').isalnum():
        raise DescriptionError(f'{where}.name: {name!r}: argument names are letters, digits, _')
    choices = None
    if 'choice' in m:
        entries = _entities(m, 'choice', where)
        choices = tuple(
            _text(_keys(c, ('value',), ('value',), f'{where}.choice[{i}]'), 'value', where) or ''
            for i, c in enumerate(entries)
        )
    default = _text(m, 'default', where)
    if choices is not None and default is not None and not has_substitution(default):
        if default not in choices:
            raise DescriptionError(
                f'{where}.default: {default!r} is not one of its choices {list(choices)}'
            )
    return ArgumentDecl(name, default, choices, _text(m, 'description', where, '') or '')


def _actions(raw: Any, where: str) -> tuple[tuple[Action, ...], dict[str, ArgumentDecl]]:
    """The entities of a list: (actions in order, the `arg`s declared among them)."""
    if not isinstance(raw, list):
        raise DescriptionError(f'{where}: expected a list of entities')
    actions: list[Action] = []
    arguments: dict[str, ArgumentDecl] = {}
    for i, item in enumerate(raw):
        w = f'{where}[{i}]'
        if not isinstance(item, dict) or len(item) != 1:
            raise DescriptionError(
                f'{w}: each entity is a mapping with one key, its kind ({", ".join(ENTITIES)})'
            )
        kind, body = next(iter(item.items()))
        kind = _ALIASES.get(kind, kind)
        w = f'{w}.{kind}'
        if kind == 'arg':
            decl = _argument(body, w)
            if decl.name in arguments:
                raise DescriptionError(f'{w}: argument {decl.name!r} declared twice')
            arguments[decl.name] = decl
        elif kind == 'let':
            m = _keys(body, _LET_KEYS, ('name', 'value'), w)
            name, value = _text(m, 'name', w) or '', _text(m, 'value', w) or ''
            actions.append(LetDecl(w, name, value, _condition(m, w)))
        elif kind == 'push-ros-namespace':
            m = _keys(body, _PUSH_NS_KEYS, ('namespace',), w)
            actions.append(PushNamespaceDecl(w, _text(m, 'namespace', w) or '', _condition(m, w)))
        elif kind == 'node':
            actions.append(_node(body, w))
        elif kind == 'executable':
            actions.append(_executable(body, w))
        elif kind == 'group':
            actions.append(_group(body, w))
        elif kind == 'include':
            actions.append(_include(body, w))
        else:
            close = difflib.get_close_matches(str(kind), ENTITIES, n=1)
            hint = f' (did you mean {close[0]!r}?)' if close else ''
            raise DescriptionError(
                f'{where}[{i}]: unknown entity {kind!r}{hint}; '
                f'the suite runs: {", ".join(ENTITIES)}'
            )
    return tuple(actions), arguments


def _first_comment(text: str) -> str:
    for line in text.splitlines():
        stripped = line.strip()
        if stripped.startswith('#'):
            return stripped.lstrip('#').strip()
        if stripped:
            break
    return ''


def parse_description(data: Any, path: Path, text: str = '') -> Description:
    """Check the parsed YAML ``data`` of launch file ``path`` into a Description."""
    where = str(path)
    if not isinstance(data, dict) or list(data) != ['launch']:
        raise DescriptionError(
            f'{where}: a ROS 2 YAML launch file has one root key, `launch:` (a list of entities)'
        )
    actions, arguments = _actions(data['launch'] or [], f'{where}: launch')
    return Description(
        path=path, description=_first_comment(text), arguments=arguments, actions=actions
    )


def load_description(path: Path) -> Description:
    """Read and check one launch file."""
    try:
        text = path.read_text(encoding='utf-8')
    except OSError as exc:
        raise DescriptionError(f'cannot read launch file {path}: {exc.strerror}') from None
    try:
        data = load_yaml(text)
    except yaml.YAMLError as exc:
        raise DescriptionError(f'{path}: not valid YAML: {exc}') from None
    return parse_description(data, path, text)
