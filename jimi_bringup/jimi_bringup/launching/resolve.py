"""Resolving a description and its arguments into a LaunchPlan: the processes to start.

Everything that can be wrong is found here, before any process starts: unknown or out-of-choice
arguments, malformed substitutions, conditions that are not booleans, include cycles, missing
or malformed parameter files, duplicate node names. Missing executables and plugins are
collected in ``LaunchPlan.problems`` (a dry run shows them as warnings; ``run`` refuses).
"""

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
import json
import os
from pathlib import Path
import re
import shlex
import shutil
import sys
from typing import Any

import yaml

from jimi_bringup.launching.description import (
    Action,
    ArgumentDecl,
    Condition,
    Description,
    GroupDecl,
    IncludeDecl,
    LetDecl,
    NodeDecl,
    ProcessDecl,
    ProcessOptions,
    PushNamespaceDecl,
    Scalar,
    load_description,
)
from jimi_bringup.launching.errors import ArgumentError, ResolutionError
from jimi_bringup.launching.packages import find_component, find_executable, plugin_importable
from jimi_bringup.launching.substitutions import (
    Context,
    has_substitution,
    parse_bool,
    substitute,
)
from jimi_bringup.launching.yaml_io import load_yaml
from jimi_common import realtime

_NAME_RE = re.compile(r'^[A-Za-z_][A-Za-z0-9_]*$')
_NS_TOKEN_RE = re.compile(r'^[A-Za-z_][A-Za-z0-9_]*$')
CONTAINER_MODULE = 'jimi_bringup.launching.container'
# Launch configurations (`let`) that compose the nodes after them: see `_Resolver.compose`.
COMPOSE_INTO = 'jimi_container'  # container name; '' = a process per node
COMPOSE_LANES = 'jimi_container_lanes'  # 'true': heavy callbacks after the fast path
COMPOSE_THREADS = 'jimi_container_threads'  # N > 0: an N-thread executor; 0: the suite's
# `let` giving the nodes after it (composed or alone) SCHED_FIFO at this priority, 0 = normal:
# JIMI_REALTIME_PRIORITY in their environment (jimi_common/realtime.py)
REALTIME_PRIORITY = 'jimi_realtime_priority'


@dataclass(frozen=True)
class NodeSpec:
    """One resolved ROS node: what goes after ``--ros-args``."""

    package: str
    executable: str | None
    name: str
    namespace: str  # absolute, '/' for the root
    plugin: str | None
    param_files: tuple[Path, ...]
    inline_params: tuple[tuple[str, Any], ...]
    remappings: tuple[tuple[str, str], ...]
    args: tuple[str, ...]
    env: tuple[tuple[str, str], ...]
    where: str

    @property
    def fqn(self) -> str:
        """Fully qualified node name, ``/ns/name``."""
        return f'{self.namespace.rstrip("/")}/{self.name}'

    def ros_args(self) -> list[str]:
        """``--ros-args -r __node:=name -r __ns:=/ns --params-file F -p k:=v -r a:=b``."""
        out = ['--ros-args', '-r', f'__node:={self.name}']
        if self.namespace != '/':
            out += ['-r', f'__ns:={self.namespace}']
        for path in self.param_files:
            out += ['--params-file', str(path)]
        for key, value in self.inline_params:
            out += ['-p', f'{key}:={format_param_value(value)}']
        for src, dst in self.remappings:
            out += ['-r', f'{src}:={dst}']
        return out


@dataclass(frozen=True)
class ProcessSpec:
    """One process to start: a node's executable, or a container of composed nodes."""

    label: str  # output prefix; unique in the plan
    kind: str  # 'node', 'container' or 'process'
    cmd: tuple[str, ...]
    env: tuple[tuple[str, str], ...]  # added to the launcher's environment
    respawn: bool
    respawn_delay: float  # s
    respawn_max_retries: int  # -1: unlimited
    required: bool
    sigint_timeout: float  # s; the same again after SIGTERM before SIGKILL
    nodes: tuple[NodeSpec, ...]


@dataclass
class LaunchPlan:
    """The processes in start order, the bound arguments, and non-fatal problems."""

    description: Description
    arguments: dict[str, str]
    processes: list[ProcessSpec] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)
    files: list[Path] = field(default_factory=list)


def format_param_value(value: Any, in_list: bool = False) -> str:
    """A parameter value as the YAML text ``-p name:=value`` expects (strings stay strings)."""
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, int | float):
        return repr(value)
    if isinstance(value, str):
        if not in_list and value:
            try:
                if load_yaml(value) == value:
                    return value
            except yaml.YAMLError:
                pass
        return "'" + value.replace("'", "''") + "'"
    if isinstance(value, list | tuple):
        return '[' + ', '.join(format_param_value(v, in_list=True) for v in value) + ']'
    raise ResolutionError(f'parameter value {value!r}: only scalars and lists can be passed')


def parse_cli_arguments(tokens: Iterable[str]) -> dict[str, str]:
    """``['source:=sim', 'record:=true']`` -> dict; anything else is an ArgumentError."""
    out: dict[str, str] = {}
    for token in tokens:
        if ':=' not in token:
            hint = ' (write name:=value)' if '=' in token else ''
            raise ArgumentError(f'launch argument {token!r} is not of the form name:=value{hint}')
        name, value = token.split(':=', 1)
        if not _NAME_RE.match(name):
            raise ArgumentError(f'launch argument name {name!r} is not a valid identifier')
        if name in out:
            raise ArgumentError(f'launch argument {name!r} given twice')
        out[name] = value
    return out


def _choices_text(decl: ArgumentDecl) -> str:
    return ' | '.join(decl.choices) if decl.choices else 'any value'


def bind_arguments(
    desc: Description,
    given: Mapping[str, str],
    environ: Mapping[str, str],
    inherited: Mapping[str, str] | None = None,
    strict: bool = True,
) -> dict[str, str]:
    """Values for every declared argument: given, else inherited, else the default.

    ``strict``: a given argument the description does not declare is an error (top level);
    includes pass only what they declare.
    """
    if strict:
        unknown = [name for name in given if name not in desc.arguments]
        if unknown:
            declared = (
                ', '.join(f'{d.name} ({_choices_text(d)})' for d in desc.arguments.values())
                or '(none)'
            )
            raise ArgumentError(
                f'{desc.path}: unknown launch argument(s) {", ".join(unknown)}; '
                f'declared: {declared}'
            )
    bound: dict[str, str] = {}
    for name, decl in desc.arguments.items():
        if name in given:
            value = given[name]
        elif inherited is not None and name in inherited:
            value = inherited[name]
        elif decl.default is not None:
            ctx = Context(arguments=bound, current_file=desc.path, environ=environ)
            value = substitute(decl.default, ctx, f'{desc.path}: arg {name}.default')
        else:
            raise ArgumentError(
                f'{desc.path}: launch argument {name!r} is required '
                f'({decl.description or "no description"}); give {name}:=<{_choices_text(decl)}>'
            )
        if decl.choices is not None and value not in decl.choices:
            raise ArgumentError(
                f'{desc.path}: {name}:={value!r} is not allowed; choices: {_choices_text(decl)}'
                + (f' ({decl.description})' if decl.description else '')
            )
        bound[name] = value
    return bound


@dataclass
class _Container:
    """A container being filled: where its process is in the plan, and its members."""

    index: int
    fields: dict[str, Any]
    entries: list[dict[str, Any]]
    nodes: list[NodeSpec]


class _Resolver:
    def __init__(self, environ: Mapping[str, str], check_installed: bool) -> None:
        self.environ = environ
        self.check_installed = check_installed
        self.processes: list[ProcessSpec] = []
        self.problems: list[str] = []
        self.files: list[Path] = []
        self._fqns: dict[str, str] = {}
        self._labels: dict[str, str] = {}
        self._containers: dict[str, _Container] = {}
        self._checked_files: dict[Path, Path] = {}  # parameter files already validated

    # -- values ---------------------------------------------------------------------------
    def text(self, value: Scalar, ctx: Context, where: str) -> str:
        if isinstance(value, bool):
            return 'true' if value else 'false'
        return substitute(str(value), ctx, where)

    def boolean(self, value: Scalar, ctx: Context, where: str) -> bool:
        return parse_bool(self.text(value, ctx, where), where)

    def number(self, value: Scalar, ctx: Context, where: str, minimum: float) -> float:
        text = self.text(value, ctx, where)
        try:
            number = float(text)
        except ValueError:
            raise ResolutionError(f'{where}: {text!r} is not a number') from None
        if not number >= minimum:
            raise ResolutionError(f'{where}: {number} is below the minimum {minimum}')
        return number

    def integer(self, value: Scalar, ctx: Context, where: str) -> int:
        text = self.text(value, ctx, where)
        try:
            return int(text)
        except ValueError:
            raise ResolutionError(f'{where}: {text!r} is not an integer') from None

    def words(self, value: str, ctx: Context, where: str) -> tuple[str, ...]:
        """A command line: substituted, then split like a shell (a '' result is no word)."""
        text = self.text(value, ctx, where)
        try:
            return tuple(shlex.split(text))
        except ValueError as exc:
            raise ResolutionError(f'{where}: {text!r} is not a command line: {exc}') from None

    def active(self, cond: Condition, ctx: Context, where: str) -> bool:
        if cond.if_ is not None:
            return self.boolean(cond.if_, ctx, f'{where}.if')
        if cond.unless is not None:
            return not self.boolean(cond.unless, ctx, f'{where}.unless')
        return True

    # -- namespaces -----------------------------------------------------------------------
    @staticmethod
    def join_ns(parent: str, ns: str, where: str) -> str:
        ns = ns.strip()
        if not ns:
            return parent
        joined = ns if ns.startswith('/') else f'{parent.rstrip("/")}/{ns}'
        tokens = [t for t in joined.strip('/').split('/')]
        if any(not _NS_TOKEN_RE.match(t) for t in tokens if t) or '//' in joined:
            raise ResolutionError(
                f'{where}.namespace: {joined!r} is not a valid ROS namespace '
                '(tokens of letters, digits and _, separated by single /)'
            )
        return '/' + '/'.join(t for t in tokens if t)

    # -- parameters -----------------------------------------------------------------------
    def param_file(self, raw: str, ctx: Context, where: str) -> Path:
        text = self.text(raw, ctx, where).strip()
        path = Path(os.path.expanduser(text))
        if not text or not path.is_file():
            raise ResolutionError(f'{where}: parameter file {text!r} does not exist')
        if path in self._checked_files:
            return self._checked_files[path]
        try:
            data = load_yaml(path.read_text(encoding='utf-8'))
        except (OSError, yaml.YAMLError) as exc:
            raise ResolutionError(
                f'{where}: parameter file {path} is not readable YAML: {exc}'
            ) from None
        if (
            not isinstance(data, dict)
            or not data
            or not all(isinstance(v, dict) and 'ros__parameters' in v for v in data.values())
        ):
            raise ResolutionError(
                f'{where}: {path} is not a ROS 2 parameter file (expected '
                '`<node name or /**>: {ros__parameters: {...}}` at the top level)'
            )
        self._checked_files[path] = path.resolve()
        return self._checked_files[path]

    def inline_params(
        self, mapping: dict[str, Any], ctx: Context, where: str, prefix: str = ''
    ) -> list[tuple[str, Any]]:
        out: list[tuple[str, Any]] = []
        for key, value in mapping.items():
            name = f'{prefix}{self.text(key, ctx, where)}'
            w = f'{where}.{name}'
            if isinstance(value, dict):
                out += self.inline_params(value, ctx, where, prefix=f'{name}.')
            elif isinstance(value, str) and has_substitution(value):
                text = substitute(value, ctx, w)
                try:
                    out.append((name, load_yaml(text) if text else ''))
                except yaml.YAMLError:
                    out.append((name, text))
            elif isinstance(value, list):
                out.append(
                    (
                        name,
                        [self.text(v, ctx, w) if isinstance(v, str) else v for v in value],
                    )
                )
            elif value is None:
                raise ResolutionError(f'{w}: parameter without a value')
            else:
                out.append((name, value))
        return out

    def env(
        self, options: ProcessOptions, ctx: Context, where: str
    ) -> tuple[tuple[str, str], ...]:
        """The ``env`` entries, substituted."""
        return tuple(
            (self.text(k, ctx, f'{where}.env'), self.text(v, ctx, f'{where}.env.{k}'))
            for k, v in options.env
        )

    def options(self, options: ProcessOptions, ctx: Context, where: str) -> dict[str, Any]:
        """ProcessSpec fields of launch's ExecuteProcess attributes."""
        return {
            'env': self.env(options, ctx, where),
            'respawn': self.boolean(options.respawn, ctx, f'{where}.respawn'),
            'respawn_delay': self.number(
                options.respawn_delay, ctx, f'{where}.respawn_delay', 0.0
            ),
            'respawn_max_retries': options.respawn_max_retries,
            'required': options.required,
            'sigint_timeout': self.number(
                options.sigterm_timeout, ctx, f'{where}.sigterm_timeout', 0.0
            ),
        }

    # -- entities -------------------------------------------------------------------------
    def process(self, decl: ProcessDecl, ctx: Context) -> ProcessSpec:
        w = decl.where
        cmd = self.words(decl.cmd, ctx, f'{w}.cmd')
        if not cmd:
            raise ResolutionError(f'{w}.cmd: the command resolves to nothing')
        if self.check_installed and shutil.which(cmd[0], path=self.environ.get('PATH')) is None:
            self.problems.append(f'{w}.cmd: {cmd[0]!r} not found on PATH')
        name = self.text(decl.name, ctx, f'{w}.name') if decl.name else Path(cmd[0]).name
        return ProcessSpec(
            label=name, kind='process', cmd=cmd, nodes=(), **self.options(decl.process, ctx, w)
        )

    def node(self, decl: NodeDecl, ctx: Context, ns: str) -> NodeSpec:
        w = decl.where
        executable = self.text(decl.executable, ctx, f'{w}.exec')
        name = self.text(decl.name, ctx, f'{w}.name') if decl.name is not None else executable
        if not name or not _NAME_RE.match(name):
            raise ResolutionError(
                f'{w}.name: {name!r} is not a valid ROS node name (letters, digits, _)'
            )
        files: list[Path] = []
        inline: list[tuple[str, Any]] = []
        for i, item in enumerate(decl.parameters):
            wi = f'{w}.param[{i}]'
            if isinstance(item, dict):
                inline += self.inline_params(item, ctx, wi)
            else:
                files.append(self.param_file(item, ctx, wi))
        package = self.text(decl.package, ctx, f'{w}.pkg')
        spec = NodeSpec(
            package=package,
            executable=executable,
            name=name,
            namespace=self.join_ns(ns, self.text(decl.namespace, ctx, w), w),
            plugin=find_component(package, executable),
            param_files=tuple(files),
            inline_params=tuple(inline),
            remappings=tuple(
                (self.text(a, ctx, f'{w}.remap'), self.text(b, ctx, f'{w}.remap'))
                for a, b in decl.remappings
            ),
            args=self.words(decl.args, ctx, f'{w}.args'),
            env=(*self.env(decl.process, ctx, w), *self.realtime_env(ctx, w)),
            where=w,
        )
        if spec.fqn in self._fqns:
            raise ResolutionError(
                f'{w}: node name {spec.fqn} is already used by {self._fqns[spec.fqn]}'
            )
        self._fqns[spec.fqn] = w
        return spec

    def realtime_env(self, ctx: Context, where: str) -> tuple[tuple[str, str], ...]:
        """JIMI_REALTIME_PRIORITY for a node after a `jimi_realtime_priority` let (if > 0)."""
        if REALTIME_PRIORITY not in ctx.arguments:
            return ()
        priority = self.integer(ctx.arguments[REALTIME_PRIORITY], ctx, REALTIME_PRIORITY)
        if not 0 <= priority <= realtime.MAX_PRIORITY:
            raise ResolutionError(
                f'{where}: {REALTIME_PRIORITY} {priority}: allowed 0..{realtime.MAX_PRIORITY} '
                '(0 = normal scheduling)'
            )
        return ((realtime.ENV_PRIORITY, str(priority)),) if priority else ()

    def add_process(self, spec: ProcessSpec, where: str) -> None:
        if spec.label in self._labels:
            raise ResolutionError(
                f'{where}: process name {spec.label!r} is already used by '
                f'{self._labels[spec.label]}'
            )
        self._labels[spec.label] = where
        self.processes.append(spec)

    def node_process(self, decl: NodeDecl, node: NodeSpec, ctx: Context) -> ProcessSpec:
        w = decl.where
        exe = find_executable(node.package, node.executable or '', self.environ)
        if exe is None and self.check_installed:
            self.problems.append(
                f'{w}: executable {node.executable!r} of package {node.package!r} not found '
                '(is the package built? run `bash scripts/setup.sh`)'
            )
        exe_text = (
            f'<{node.package}/{node.executable}: not installed>' if exe is None else str(exe)
        )
        return ProcessSpec(
            label=node.name if node.namespace == '/' else node.fqn.lstrip('/'),
            kind='node',
            cmd=(exe_text, *node.args, *node.ros_args()),
            nodes=(node,),
            **{**self.options(decl.process, ctx, w), 'env': node.env},
        )

    def compose(self, decl: NodeDecl, node: NodeSpec, ctx: Context, container: str) -> None:
        """Add ``node`` to the container process ``container`` (started by its first node).

        The launch configuration ``jimi_container`` (a ``let``) names the container of the
        nodes after it; ``jimi_container_lanes`` and ``jimi_container_threads`` configure it
        (read when its first node arrives). ``ros2 launch`` ignores these configurations and
        runs a process per node: the same graph, uncomposed. The container is required when
        one of its nodes is (``on_exit: shutdown``) and waits the longest sigterm_timeout of
        its nodes; a node's respawn policy applies only to a node in its own process.
        """
        w = decl.where
        if node.plugin is None:
            raise ResolutionError(
                f'{w}: {node.package}/{node.executable} is not a composable node (no entry '
                f"'{node.executable}' in {node.package}'s 'jimi_components' entry points); "
                f"set `let: {{name: {COMPOSE_INTO}, value: ''}}` before it to run it alone"
            )
        if self.check_installed and not plugin_importable(node.plugin):
            self.problems.append(f'{w}: module of {node.plugin!r} not found')
        entry = {'plugin': node.plugin, 'name': node.name, 'ros_args': node.ros_args()}
        options = self.options(decl.process, ctx, w)
        known = self._containers.get(container)
        if known is not None:
            known.entries.append(entry)
            known.nodes.append(node)
            first = self.processes[known.index]
            self.processes[known.index] = replace(
                first,
                cmd=self._container_cmd(known.fields, known.entries),
                env=tuple(dict((*first.env, *node.env)).items()),  # a name once, last wins
                required=first.required or options['required'],
                sigint_timeout=max(first.sigint_timeout, options['sigint_timeout']),
                nodes=tuple(known.nodes),
            )
            return
        threads = self.integer(ctx.arguments.get(COMPOSE_THREADS, '0'), ctx, COMPOSE_THREADS)
        if threads < 0:
            raise ResolutionError(f'{w}: {COMPOSE_THREADS} {threads} is negative')
        fields = {
            'name': container,
            'namespace': node.namespace,
            'threads': threads,
            'intra_process': True,
            'lanes': self.boolean(ctx.arguments.get(COMPOSE_LANES, 'true'), ctx, COMPOSE_LANES),
        }
        if not _NAME_RE.match(container):
            raise ResolutionError(f'{w}: {COMPOSE_INTO} {container!r} is not a valid node name')
        self._containers[container] = _Container(len(self.processes), fields, [entry], [node])
        self.add_process(
            ProcessSpec(
                label=container,
                kind='container',
                cmd=self._container_cmd(fields, [entry]),
                env=node.env,
                respawn=False,
                respawn_delay=0.0,
                respawn_max_retries=-1,
                required=options['required'],
                sigint_timeout=options['sigint_timeout'],
                nodes=(node,),
            ),
            w,
        )

    @staticmethod
    def _container_cmd(fields: dict[str, Any], entries: list[dict[str, Any]]) -> tuple[str, ...]:
        spec_json = json.dumps({**fields, 'nodes': entries}, separators=(',', ':'))
        return (sys.executable, '-m', CONTAINER_MODULE, spec_json)

    def actions(
        self, actions: Sequence[Action], ctx: Context, ns: str, stack: tuple[Path, ...]
    ) -> tuple[Context, str]:
        """Resolve ``actions`` in order; returns the context and namespace after them."""
        for action in actions:
            if not self.active(action.condition, ctx, action.where):
                continue
            if isinstance(action, LetDecl):
                name = self.text(action.name, ctx, f'{action.where}.name')
                value = self.text(action.value, ctx, f'{action.where}.value')
                ctx = replace(ctx, arguments={**ctx.arguments, name: value})
            elif isinstance(action, PushNamespaceDecl):
                pushed = self.text(action.namespace, ctx, action.where)
                ns = self.join_ns(ns, pushed, action.where)
            elif isinstance(action, NodeDecl):
                spec = self.node(action, ctx, ns)
                container = ctx.arguments.get(COMPOSE_INTO, '')
                if container:
                    self.compose(action, spec, ctx, container)
                else:
                    self.add_process(self.node_process(action, spec, ctx), action.where)
            elif isinstance(action, GroupDecl):
                inner_ctx, inner_ns = self.actions(action.actions, ctx, ns, stack)
                if not action.scoped:
                    ctx, ns = inner_ctx, inner_ns
            elif isinstance(action, IncludeDecl):
                self.include(action, ctx, ns, stack)
            else:
                self.add_process(self.process(action, ctx), action.where)
        return ctx, ns

    def include(self, decl: IncludeDecl, ctx: Context, ns: str, stack: tuple[Path, ...]) -> None:
        """The included file sees every configuration of the includer, and its own args.

        What it sets (`let`, namespaces) stays inside it, as if it were in a scoped group.
        """
        w = decl.where
        text = self.text(decl.file, ctx, f'{w}.file')
        path = Path(os.path.expanduser(text))
        if not path.is_absolute() and ctx.current_file is not None:
            path = ctx.current_file.parent / path
        path = path.resolve()
        if path in stack:
            chain = ' -> '.join(str(p) for p in (*stack, path))
            raise ResolutionError(f'{w}: include cycle: {chain}')
        if not path.is_file():
            raise ResolutionError(f'{w}.file: launch file {str(path)!r} does not exist')
        child = load_description(path)
        self.files.append(path)
        given = {
            self.text(k, ctx, f'{w}.arg'): self.text(v, ctx, f'{w}.arg.{k}')
            for k, v in decl.arguments
        }
        unknown = [k for k in given if k not in child.arguments]
        if unknown:
            raise ArgumentError(
                f'{w}.arg: {path} declares no argument(s) {", ".join(unknown)} '
                f'(declared: {", ".join(child.arguments) or "(none)"})'
            )
        bound = bind_arguments(child, given, self.environ, inherited=ctx.arguments, strict=False)
        child_ctx = Context(
            arguments={**ctx.arguments, **bound}, current_file=path, environ=self.environ
        )
        self.actions(child.actions, child_ctx, ns, (*stack, path))


def resolve(
    desc: Description,
    given: Mapping[str, str],
    environ: Mapping[str, str] | None = None,
    check_installed: bool = True,
) -> LaunchPlan:
    """Bind ``given`` arguments and resolve ``desc`` into the processes to start."""
    env = dict(os.environ) if environ is None else dict(environ)
    bound = bind_arguments(desc, given, env)
    resolver = _Resolver(env, check_installed)
    ctx = Context(arguments=bound, current_file=desc.path, environ=env)
    path = desc.path.resolve()
    resolver.files.append(path)
    resolver.actions(desc.actions, ctx, '/', (path,))
    return LaunchPlan(
        description=desc,
        arguments=bound,
        processes=resolver.processes,
        problems=resolver.problems,
        files=resolver.files,
    )
