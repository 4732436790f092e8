"""Resolving a description and its arguments into a LaunchPlan: the processes to start.

Everything that can be wrong is found here, before any process starts: unknown or out-of-choice
arguments, malformed substitutions, conditions that are not booleans, include cycles, missing
or malformed parameter files, duplicate node names. Missing executables and plugins are
collected in ``LaunchPlan.problems`` (a dry run shows them as warnings; ``run`` refuses).
"""

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from datetime import datetime
import json
import os
from pathlib import Path
import re
import shutil
import sys
from typing import Any

import yaml

from jimi_bringup.launching.description import (
    Action,
    ArgumentDecl,
    Condition,
    ContainerDecl,
    Description,
    GroupDecl,
    IncludeDecl,
    NodeDecl,
    ProcessDecl,
    Scalar,
    load_description,
)
from jimi_bringup.launching.errors import ArgumentError, ResolutionError
from jimi_bringup.launching.packages import find_executable, plugin_importable
from jimi_bringup.launching.substitutions import (
    Context,
    has_substitution,
    parse_bool,
    substitute,
)
from jimi_bringup.launching.yaml_io import load_yaml

_NAME_RE = re.compile(r'^[A-Za-z_][A-Za-z0-9_]*$')
_NS_TOKEN_RE = re.compile(r'^[A-Za-z_][A-Za-z0-9_]*$')
CONTAINER_MODULE = 'jimi_bringup.launching.container'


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
    now: datetime | None = None,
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
            ctx = Context(
                arguments=bound,
                current_file=desc.path,
                environ=environ,
                now=now if now is not None else datetime.now(),
            )
            value = substitute(decl.default, ctx, f'{desc.path}: arguments.{name}.default')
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


class _Resolver:
    def __init__(self, environ: Mapping[str, str], check_installed: bool, now: datetime) -> None:
        self.environ = environ
        self.now = now
        self.check_installed = check_installed
        self.processes: list[ProcessSpec] = []
        self.problems: list[str] = []
        self.files: list[Path] = []
        self._fqns: dict[str, str] = {}
        self._labels: dict[str, str] = {}
        # containers by name: (index in processes, spec fields, node entries, node specs)
        self._containers: dict[str, tuple[int, dict[str, Any], list[Any], list[NodeSpec]]] = {}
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
    def param_file(self, raw: str, ctx: Context, where: str) -> Path | None:
        text = self.text(raw, ctx, where).strip()
        if not text:
            return None  # e.g. params:='' (no override file): nothing to pass
        path = Path(os.path.expanduser(text))
        if not path.is_absolute() and ctx.current_file is not None:
            path = ctx.current_file.parent / path
        if not path.is_file():
            raise ResolutionError(f'{where}: parameter file {str(path)!r} does not exist')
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
            name = f'{prefix}{key}'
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

    def argv(self, items: Sequence[str], ctx: Context, where: str) -> tuple[str, ...]:
        """Substituted command-line items; those that resolve to '' are dropped."""
        values = (self.text(a, ctx, f'{where}[{i}]') for i, a in enumerate(items))
        return tuple(v for v in values if v != '')

    def process(self, decl: ProcessDecl, ctx: Context) -> ProcessSpec:
        w = decl.where
        name = self.text(decl.name, ctx, f'{w}.name')
        cmd = list(self.argv(decl.cmd, ctx, f'{w}.cmd'))
        if decl.package is not None and decl.executable is not None:
            package = self.text(decl.package, ctx, f'{w}.package')
            executable = self.text(decl.executable, ctx, f'{w}.executable')
            exe = find_executable(package, executable, self.environ)
            if exe is None and self.check_installed:
                self.problems.append(
                    f'{w}: executable {executable!r} of package {package!r} not found'
                )
            if exe is None:
                cmd.insert(0, f'<{package}/{executable}: not installed>')
            else:
                cmd.insert(0, str(exe))
        elif not cmd:
            raise ResolutionError(f'{w}.cmd: the command resolves to nothing')
        elif self.check_installed and shutil.which(cmd[0], path=self.environ.get('PATH')) is None:
            self.problems.append(f'{w}.cmd: {cmd[0]!r} not found on PATH')
        return ProcessSpec(
            label=name,
            kind='process',
            cmd=tuple(cmd),
            env=tuple((k, self.text(v, ctx, f'{w}.env.{k}')) for k, v in decl.env),
            respawn=self.boolean(decl.respawn, ctx, f'{w}.respawn'),
            respawn_delay=self.number(decl.respawn_delay, ctx, f'{w}.respawn_delay', 0.0),
            respawn_max_retries=self.integer(
                decl.respawn_max_retries, ctx, f'{w}.respawn_max_retries'
            ),
            required=self.boolean(decl.required, ctx, f'{w}.required'),
            sigint_timeout=self.number(decl.sigint_timeout, ctx, f'{w}.sigint_timeout', 0.0),
            nodes=(),
        )

    # -- actions --------------------------------------------------------------------------
    def node(self, decl: NodeDecl, ctx: Context, ns: str) -> NodeSpec:
        w = decl.where
        executable = None if decl.executable is None else self.text(decl.executable, ctx, w)
        name = self.text(decl.name, ctx, f'{w}.name') if decl.name is not None else executable
        if not name or not _NAME_RE.match(name):
            raise ResolutionError(
                f'{w}.name: {name!r} is not a valid ROS node name (letters, digits, _)'
            )
        files: list[Path] = []
        inline: list[tuple[str, Any]] = []
        for i, item in enumerate(decl.parameters):
            wi = f'{w}.parameters[{i}]'
            if isinstance(item, dict):
                inline += self.inline_params(item, ctx, wi)
            else:
                path = self.param_file(item, ctx, wi)
                if path is not None:
                    files.append(path)
        spec = NodeSpec(
            package=self.text(decl.package, ctx, f'{w}.package'),
            executable=executable,
            name=name,
            namespace=self.join_ns(ns, self.text(decl.namespace, ctx, w), w),
            plugin=None if decl.plugin is None else self.text(decl.plugin, ctx, f'{w}.plugin'),
            param_files=tuple(files),
            inline_params=tuple(inline),
            remappings=tuple(
                (self.text(a, ctx, f'{w}.remappings'), self.text(b, ctx, f'{w}.remappings'))
                for a, b in decl.remappings
            ),
            args=self.argv(decl.args, ctx, f'{w}.args'),
            env=tuple((k, self.text(v, ctx, f'{w}.env.{k}')) for k, v in decl.env),
            where=w,
        )
        if spec.fqn in self._fqns:
            raise ResolutionError(
                f'{w}: node name {spec.fqn} is already used by {self._fqns[spec.fqn]}'
            )
        self._fqns[spec.fqn] = w
        return spec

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
        if node.executable is None:
            raise ResolutionError(
                f'{w}: node {node.name!r} has only a plugin; give `executable:` to run it '
                'in its own process (compose:=false)'
            )
        exe = find_executable(node.package, node.executable, self.environ)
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
            env=node.env,
            respawn=self.boolean(decl.respawn, ctx, f'{w}.respawn'),
            respawn_delay=self.number(decl.respawn_delay, ctx, f'{w}.respawn_delay', 0.0),
            respawn_max_retries=self.integer(
                decl.respawn_max_retries, ctx, f'{w}.respawn_max_retries'
            ),
            required=self.boolean(decl.required, ctx, f'{w}.required'),
            sigint_timeout=self.number(decl.sigint_timeout, ctx, f'{w}.sigint_timeout', 0.0),
            nodes=(node,),
        )

    def container(self, decl: ContainerDecl, ctx: Context, ns: str) -> None:
        w = decl.where
        inner_ns = self.join_ns(ns, self.text(decl.namespace, ctx, w), w)
        compose = self.boolean(decl.compose, ctx, f'{w}.compose')
        members = [
            (n, self.node(n, ctx, inner_ns))
            for n in decl.nodes
            if self.active(n.condition, ctx, n.where)
        ]
        if not compose:
            for n, spec in members:
                self.add_process(self.node_process(n, spec, ctx), n.where)
            return
        if not members:
            return
        entries = []
        for n, spec in members:
            if spec.plugin is None:
                raise ResolutionError(
                    f'{n.where}: composed nodes need `plugin: package.module:ClassName`'
                )
            if ':' not in spec.plugin:
                raise ResolutionError(
                    f'{n.where}.plugin: {spec.plugin!r} is not of the form '
                    'package.module:ClassName'
                )
            if self.check_installed and not plugin_importable(spec.plugin):
                self.problems.append(f'{n.where}.plugin: module of {spec.plugin!r} not found')
            entries.append({'plugin': spec.plugin, 'name': spec.name, 'ros_args': spec.ros_args()})
        name = self.text(decl.name, ctx, f'{w}.name')
        env: list[tuple[str, str]] = []
        for _, spec in members:
            env += list(spec.env)
        threads = self.integer(decl.threads, ctx, f'{w}.threads')
        if threads < 0:
            raise ResolutionError(f'{w}.threads: {threads} is negative (0 = the suite executor)')
        intra = self.boolean(decl.intra_process, ctx, f'{w}.intra_process')
        lanes = self.boolean(decl.lanes, ctx, f'{w}.lanes')
        if name in self._containers:
            # A container declared again (e.g. by an include) adds its nodes to the first
            # declaration's process, as ROS's load_composable_node does.
            required = self.boolean(decl.required, ctx, f'{w}.required') or any(
                self.boolean(n.required, ctx, f'{n.where}.required') for n, _ in members
            )
            self._merge_container(name, entries, [spec for _, spec in members], env, required)
            return
        fields = {
            'name': name,
            'namespace': inner_ns,
            'threads': threads,
            'intra_process': intra,
            'lanes': lanes,
        }
        spec_json = json.dumps({**fields, 'nodes': entries}, separators=(',', ':'))
        self._containers[name] = (len(self.processes), fields, entries, [s for _, s in members])
        self.add_process(
            ProcessSpec(
                label=name,
                kind='container',
                cmd=(sys.executable, '-m', CONTAINER_MODULE, spec_json),
                env=tuple(env),
                respawn=self.boolean(decl.respawn, ctx, f'{w}.respawn'),
                respawn_delay=self.number(decl.respawn_delay, ctx, f'{w}.respawn_delay', 0.0),
                respawn_max_retries=self.integer(
                    decl.respawn_max_retries, ctx, f'{w}.respawn_max_retries'
                ),
                required=self.boolean(decl.required, ctx, f'{w}.required')
                or any(self.boolean(n.required, ctx, f'{n.where}.required') for n, _ in members),
                sigint_timeout=self.number(decl.sigint_timeout, ctx, f'{w}.sigint_timeout', 0.0),
                nodes=tuple(spec for _, spec in members),
            ),
            w,
        )

    def _merge_container(
        self,
        name: str,
        entries: list[Any],
        specs: list[NodeSpec],
        env: list[tuple[str, str]],
        required: bool,
    ) -> None:
        index, fields, old_entries, old_specs = self._containers[name]
        old_entries.extend(entries)
        old_specs.extend(specs)
        first = self.processes[index]
        spec_json = json.dumps({**fields, 'nodes': old_entries}, separators=(',', ':'))
        self.processes[index] = replace(
            first,
            cmd=(sys.executable, '-m', CONTAINER_MODULE, spec_json),
            env=(*first.env, *env),
            required=first.required or required,
            nodes=tuple(old_specs),
        )

    def actions(
        self, actions: Sequence[Action], ctx: Context, ns: str, stack: tuple[Path, ...]
    ) -> None:
        for action in actions:
            if not self.active(action.condition, ctx, action.where):
                continue
            if isinstance(action, NodeDecl):
                spec = self.node(action, ctx, ns)
                self.add_process(self.node_process(action, spec, ctx), action.where)
            elif isinstance(action, GroupDecl):
                inner = self.join_ns(
                    ns, self.text(action.namespace, ctx, action.where), action.where
                )
                self.actions(action.actions, ctx, inner, stack)
            elif isinstance(action, IncludeDecl):
                self.include(action, ctx, ns, stack)
            elif isinstance(action, ProcessDecl):
                self.add_process(self.process(action, ctx), action.where)
            else:
                self.container(action, ctx, ns)

    def include(self, decl: IncludeDecl, ctx: Context, ns: str, stack: tuple[Path, ...]) -> None:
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
            raise ResolutionError(f'{w}.file: launch description {str(path)!r} does not exist')
        child = load_description(path)
        self.files.append(path)
        given = {k: self.text(v, ctx, f'{w}.arguments.{k}') for k, v in decl.arguments}
        unknown = [k for k in given if k not in child.arguments]
        if unknown:
            raise ArgumentError(
                f'{w}.arguments: {path} declares no argument(s) {", ".join(unknown)} '
                f'(declared: {", ".join(child.arguments) or "(none)"})'
            )
        bound = bind_arguments(
            child, given, self.environ, inherited=ctx.arguments, strict=False, now=self.now
        )
        child_ctx = Context(arguments=bound, current_file=path, environ=self.environ, now=self.now)
        self.actions(child.actions, child_ctx, ns, (*stack, path))


def resolve(
    desc: Description,
    given: Mapping[str, str],
    environ: Mapping[str, str] | None = None,
    check_installed: bool = True,
) -> LaunchPlan:
    """Bind ``given`` arguments and resolve ``desc`` into the processes to start."""
    env = dict(os.environ) if environ is None else dict(environ)
    now = datetime.now()
    bound = bind_arguments(desc, given, env, now=now)
    resolver = _Resolver(env, check_installed, now)
    ctx = Context(arguments=bound, current_file=desc.path, environ=env, now=now)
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
