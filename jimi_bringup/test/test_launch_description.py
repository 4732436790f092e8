"""Launch descriptions without processes: parsing, substitution, conditions, includes, errors."""

from pathlib import Path
import textwrap

import pytest

from jimi_bringup.launching.description import (
    ContainerDecl,
    GroupDecl,
    NodeDecl,
    load_description,
)
from jimi_bringup.launching.errors import (
    ArgumentError,
    DescriptionError,
    ResolutionError,
    SubstitutionError,
)
from jimi_bringup.launching.resolve import (
    CONTAINER_MODULE,
    format_param_value,
    parse_cli_arguments,
    resolve,
)
from jimi_bringup.launching.substitutions import Context, has_substitution, substitute


def write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def params_file(tmp_path: Path, name: str = 'p.yaml') -> Path:
    return write(tmp_path, name, '/**:\n  ros__parameters:\n    rate: 100.0\n')


ENV = {'AMENT_PREFIX_PATH': '', 'HOME': '/home/test'}


# -- substitutions -------------------------------------------------------------------------


def sub(text: str, **arguments: str) -> str:
    return substitute(text, Context(arguments=arguments, environ=ENV), 'test')


def test_substitution_var_env_and_literal_text() -> None:
    assert sub('a/$(var x)/b', x='mid') == 'a/mid/b'
    assert sub('$(env HOME)/runs') == '/home/test/runs'
    assert sub('$(env NOPE fallback)') == 'fallback'
    assert sub('cost $$5') == 'cost $5'


def test_substitution_nested_and_boolean_functions() -> None:
    assert sub('$(eq $(var source) sim)', source='sim') == 'true'
    assert sub('$(eq $(var source) sim)', source='hardware') == 'false'
    assert sub('$(ne $(var a) $(var b))', a='1', b='2') == 'true'
    assert sub('$(not $(var r))', r='true') == 'false'
    assert sub('$(and true $(var r))', r='yes') == 'true'
    assert sub('$(or false 0)') == 'false'
    assert sub('$(in $(var s) sim sim_udp)', s='sim_udp') == 'true'
    assert sub("$(eq 'a b' $(var s))", s='a b') == 'true'


@pytest.mark.parametrize(
    ('text', 'match'),
    [
        ('$(var missing)', r"no launch argument 'missing' \(declared: x\)"),
        ('$(bogus 1)', r'unknown substitution \$\(bogus'),
        ('$(var x', r'unterminated'),
        ('$(env NOT_SET_ANYWHERE)', r'environment variable is not set'),
        ('$(not maybe)', r"'maybe' is not a boolean"),
        ('$(eq a)', r'takes two arguments'),
    ],
)
def test_substitution_errors_name_the_problem(text: str, match: str) -> None:
    with pytest.raises(SubstitutionError, match=match):
        sub(text, x='1')


def test_has_substitution_ignores_escapes() -> None:
    assert has_substitution('$(var x)')
    assert not has_substitution('$$(var x)')
    assert not has_substitution('plain')


# -- parsing and schema ------------------------------------------------------------------


def test_parse_full_description(tmp_path: Path) -> None:
    path = write(
        tmp_path,
        'full.yaml',
        """
        description: everything
        arguments:
          source: {default: sim, choices: [sim, hardware], description: data source}
          rate: {default: 10}
        actions:
          - node:
              package: jimi_bringup
              executable: heartbeat
              remappings: [[a, b], {from: c, to: d}]
              respawn: true
              respawn_delay: 0.5
          - group:
              namespace: ns
              if: $(eq $(var source) sim)
              actions:
                - node: {package: jimi_bringup, executable: relay, args: '--x 1'}
          - container:
              name: box
              nodes:
                - node: {package: p, plugin: 'p.m:C', name: n}
        """,
    )
    desc = load_description(path)
    assert desc.description == 'everything'
    assert list(desc.arguments) == ['source', 'rate']
    assert desc.arguments['source'].choices == ('sim', 'hardware')
    assert desc.arguments['rate'].default == '10'
    node, group, container = desc.actions
    assert isinstance(node, NodeDecl) and node.remappings == (('a', 'b'), ('c', 'd'))
    assert node.respawn is True and node.respawn_delay == 0.5
    assert isinstance(group, GroupDecl) and group.namespace == 'ns'
    inner = group.actions[0]
    assert isinstance(inner, NodeDecl) and inner.args == ('--x', '1')
    assert isinstance(container, ContainerDecl) and container.nodes[0].plugin == 'p.m:C'


@pytest.mark.parametrize(
    ('body', 'match'),
    [
        (
            'actions:\n  - node: {package: a, executable: b, paramters: []}\n',
            r"actions\[0\]\.node: unknown key 'paramters' \(did you mean 'parameters'\?\)",
        ),
        ('actoins: []\n', r"unknown key 'actoins' \(did you mean 'actions'\?\)"),
        ('actions:\n  - nod: {package: a}\n', r"unknown action 'nod' \(did you mean 'node'\?\)"),
        ('actions:\n  - node: {executable: b}\n', r"missing required key 'package'"),
        ('actions:\n  - node: {package: a}\n', r'give `executable:`'),
        ('arguments:\n  s: {default: x, choices: [a, b]}\n', r"'x' is not one of its choices"),
        ('arguments:\n  s: {defualt: x}\n', r"unknown key 'defualt'"),
        ('actions:\n  - group: {actions: [], if: a, unless: b}\n', r'not both'),
        ('actions: {node: {}}\n', r'expected a list of actions'),
        ('actions:\n  - node: {package: a, executable: b}\n    group: {}\n', r'exactly one'),
    ],
)
def test_schema_errors_name_file_place_and_allowed(tmp_path: Path, body: str, match: str) -> None:
    path = write(tmp_path, 'bad.yaml', body)
    with pytest.raises(DescriptionError, match=match) as info:
        load_description(path)
    assert str(path) in str(info.value)


def test_invalid_yaml_and_missing_file(tmp_path: Path) -> None:
    with pytest.raises(DescriptionError, match='not valid YAML'):
        load_description(write(tmp_path, 'x.yaml', 'actions: [\n'))
    with pytest.raises(DescriptionError, match='cannot read'):
        load_description(tmp_path / 'absent.yaml')


# -- arguments -----------------------------------------------------------------------------


def test_cli_argument_parsing() -> None:
    assert parse_cli_arguments(['a:=1', 'b:=x:=y', 'c:=']) == {'a': '1', 'b': 'x:=y', 'c': ''}
    with pytest.raises(ArgumentError, match=r'name:=value\)'):
        parse_cli_arguments(['source=sim'])
    with pytest.raises(ArgumentError, match='given twice'):
        parse_cli_arguments(['a:=1', 'a:=2'])


SOURCE_DESC = """
arguments:
  source: {default: sim_udp, choices: [sim_udp, sim, hardware], description: where data comes from}
  needed: {description: no default}
actions: []
"""


def test_out_of_choice_argument_lists_the_choices(tmp_path: Path) -> None:
    desc = load_description(write(tmp_path, 'a.yaml', SOURCE_DESC))
    with pytest.raises(
        ArgumentError,
        match=r"source:='typo' is not allowed; choices: "
        r'sim_udp \| sim \| hardware',
    ):
        resolve(desc, {'source': 'typo', 'needed': '1'}, ENV)


def test_unknown_and_missing_arguments(tmp_path: Path) -> None:
    desc = load_description(write(tmp_path, 'a.yaml', SOURCE_DESC))
    with pytest.raises(
        ArgumentError,
        match=r'unknown launch argument\(s\) sourc; declared: '
        r'source \(sim_udp \| sim \| hardware\)',
    ):
        resolve(desc, {'sourc': 'sim', 'needed': '1'}, ENV)
    with pytest.raises(ArgumentError, match=r"'needed' is required \(no default\)"):
        resolve(desc, {}, ENV)
    plan = resolve(desc, {'needed': 'x'}, ENV)
    assert plan.arguments == {'source': 'sim_udp', 'needed': 'x'}


def test_default_may_use_earlier_arguments(tmp_path: Path) -> None:
    desc = load_description(
        write(tmp_path, 'a.yaml', 'arguments:\n  a: {default: x}\n  b: {default: $(var a)/y}\n')
    )
    assert resolve(desc, {}, ENV).arguments['b'] == 'x/y'
    assert resolve(desc, {'a': 'q'}, ENV).arguments['b'] == 'q/y'


# -- resolution: nodes, conditions, groups, includes, containers ---------------------------


def node_desc(tmp_path: Path, extra: str = '') -> Path:
    pfile = params_file(tmp_path)
    return write(
        tmp_path,
        'n.yaml',
        f"""
        arguments:
          record: {{default: 'false', choices: ['true', 'false']}}
          params: {{default: ''}}
          ns: {{default: robot}}
        actions:
          - group:
              namespace: $(var ns)
              actions:
                - node:
                    package: jimi_bringup
                    executable: heartbeat
                    name: beat
                    parameters:
                      - {pfile}
                      - $(var params)
                      - period: 0.5
                        label: $(var ns)
                        nested: {{gain: 2}}
                        flag: '$(var record)'
                    remappings: {{heartbeat: /beats}}
                    env: {{FOO: $(var ns)}}
                    required: true
                - node:
                    package: jimi_bringup
                    executable: relay
                    namespace: /abs
                    if: $(var record)
                - node:
                    package: jimi_bringup
                    executable: relay
                    name: relay2
                    unless: $(var record)
        {extra}
        """,
    )


def test_resolved_node_command_line(tmp_path: Path) -> None:
    plan = resolve(load_description(node_desc(tmp_path)), {}, ENV)
    beat, relay2 = plan.processes
    assert beat.label == 'robot/beat' and beat.required and not beat.respawn
    node = beat.nodes[0]
    assert node.fqn == '/robot/beat'
    args = list(beat.cmd[1:])
    assert args[:5] == ['--ros-args', '-r', '__node:=beat', '-r', '__ns:=/robot']
    assert args[5:7] == ['--params-file', str((tmp_path / 'p.yaml').resolve())]
    assert '-p' in args and 'period:=0.5' in args and 'label:=robot' in args
    assert 'nested.gain:=2' in args and 'flag:=false' in args
    assert args[-2:] == ['-r', 'heartbeat:=/beats']
    assert dict(beat.env) == {'FOO': 'robot'}
    # unless: record (false) -> relay2 runs; if: record -> the /abs relay does not.
    assert relay2.nodes[0].fqn == '/robot/relay2'
    # The missing executables are problems, not errors (dry-run shows them).
    assert len(plan.problems) == 2 and 'heartbeat' in plan.problems[0]


def test_condition_switches_nodes_and_absolute_namespace(tmp_path: Path) -> None:
    plan = resolve(
        load_description(node_desc(tmp_path)), {'record': 'true'}, ENV, check_installed=False
    )
    assert [p.nodes[0].fqn for p in plan.processes] == ['/robot/beat', '/abs/relay']


def test_extra_params_file_is_passed_after_the_shipped_one(tmp_path: Path) -> None:
    extra = params_file(tmp_path, 'override.yaml')
    plan = resolve(
        load_description(node_desc(tmp_path)), {'params': str(extra)}, ENV, check_installed=False
    )
    cmd = list(plan.processes[0].cmd)
    files = [cmd[i + 1] for i, a in enumerate(cmd) if a == '--params-file']
    assert files == [str((tmp_path / 'p.yaml').resolve()), str(extra.resolve())]


def test_missing_parameter_file_is_a_clear_error(tmp_path: Path) -> None:
    desc = load_description(node_desc(tmp_path))
    with pytest.raises(ResolutionError, match=r"parameter file '/no/such.yaml' does not exist"):
        resolve(desc, {'params': '/no/such.yaml'}, ENV)


def test_parameter_file_that_is_not_a_ros_parameter_file(tmp_path: Path) -> None:
    bad = write(tmp_path, 'bad_params.yaml', 'rate: 100.0\n')
    desc = load_description(node_desc(tmp_path))
    with pytest.raises(ResolutionError, match='not a ROS 2 parameter file'):
        resolve(desc, {'params': str(bad)}, ENV)


def test_condition_must_be_boolean(tmp_path: Path) -> None:
    path = write(
        tmp_path,
        'c.yaml',
        """
        arguments: {x: {default: maybe}}
        actions:
          - node: {package: a, executable: b, if: $(var x)}
        """,
    )
    with pytest.raises(
        SubstitutionError, match=r"actions\[0\]\.node\.if: 'maybe' is not a boolean"
    ):
        resolve(load_description(path), {}, ENV, check_installed=False)


def test_duplicate_node_names_and_bad_names(tmp_path: Path) -> None:
    dup = write(
        tmp_path,
        'd.yaml',
        """
        actions:
          - node: {package: a, executable: b, name: same}
          - node: {package: a, executable: c, name: same}
        """,
    )
    with pytest.raises(ResolutionError, match=r'node name /same is already used'):
        resolve(load_description(dup), {}, ENV, check_installed=False)
    bad = write(tmp_path, 'b.yaml', 'actions:\n  - node: {package: a, executable: b-c}\n')
    with pytest.raises(ResolutionError, match='not a valid ROS node name'):
        resolve(load_description(bad), {}, ENV, check_installed=False)
    badns = write(
        tmp_path, 'ns.yaml', 'actions:\n  - node: {package: a, executable: b, namespace: 1x}\n'
    )
    with pytest.raises(ResolutionError, match='not a valid ROS namespace'):
        resolve(load_description(badns), {}, ENV, check_installed=False)


def test_include_passes_and_inherits_arguments(tmp_path: Path) -> None:
    write(
        tmp_path,
        'child.yaml',
        """
        arguments:
          source: {default: sim, choices: [sim, hardware]}
          who: {default: child}
        actions:
          - node: {package: a, executable: b, name: $(var who), if: $(eq $(var source) hardware)}
        """,
    )
    parent = write(
        tmp_path,
        'parent.yaml',
        """
        arguments:
          source: {default: hardware, choices: [sim, hardware]}
        actions:
          - group:
              namespace: g
              actions:
                - include: {file: $(dirname)/child.yaml, arguments: {who: named}}
          - include: {file: child.yaml, if: $(eq $(var source) sim)}
        """,
    )
    plan = resolve(load_description(parent), {}, ENV, check_installed=False)
    # source inherited (hardware) -> the child node runs, named by the include's argument.
    assert [p.nodes[0].fqn for p in plan.processes] == ['/g/named']
    assert len(plan.files) == 2
    plan = resolve(load_description(parent), {'source': 'sim'}, ENV, check_installed=False)
    assert plan.processes == []


def test_include_errors(tmp_path: Path) -> None:
    write(tmp_path, 'loop_a.yaml', 'actions:\n  - include: {file: loop_b.yaml}\n')
    write(tmp_path, 'loop_b.yaml', 'actions:\n  - include: {file: loop_a.yaml}\n')
    with pytest.raises(ResolutionError, match='include cycle'):
        resolve(load_description(tmp_path / 'loop_a.yaml'), {}, ENV)
    missing = write(tmp_path, 'm.yaml', 'actions:\n  - include: {file: nope.yaml}\n')
    with pytest.raises(ResolutionError, match='does not exist'):
        resolve(load_description(missing), {}, ENV)
    write(tmp_path, 'kid.yaml', 'arguments: {a: {default: x}}\n')
    wrong = write(
        tmp_path, 'w.yaml', 'actions:\n  - include: {file: kid.yaml, arguments: {b: 1}}\n'
    )
    with pytest.raises(ArgumentError, match=r'declares no argument\(s\) b'):
        resolve(load_description(wrong), {}, ENV)


CONTAINER = """
arguments:
  compose: {default: 'true', choices: ['true', 'false']}
actions:
  - container:
      name: box
      compose: $(var compose)
      required: true
      nodes:
        - node:
            package: jimi_bringup
            executable: heartbeat
            plugin: 'jimi_bringup.test_nodes:Heartbeat'
            name: hb
        - node:
            package: jimi_bringup
            executable: relay
            plugin: 'jimi_bringup.test_nodes:Relay'
            remappings: {input: heartbeat}
"""


def test_container_composed_is_one_process(tmp_path: Path) -> None:
    import json

    plan = resolve(load_description(write(tmp_path, 'c.yaml', CONTAINER)), {}, ENV)
    (proc,) = plan.processes
    assert proc.kind == 'container' and proc.label == 'box' and proc.required
    assert proc.cmd[1:3] == ('-m', CONTAINER_MODULE)
    spec = json.loads(proc.cmd[3])
    assert [n['name'] for n in spec['nodes']] == ['hb', 'relay']
    assert spec['threads'] == 0  # 0: the suite's executor (jimi_common.executor)
    assert spec['nodes'][1]['ros_args'][-2:] == ['-r', 'input:=heartbeat']
    assert plan.problems == []  # the plugin modules are importable


def test_container_not_composed_is_one_process_per_node(tmp_path: Path) -> None:
    plan = resolve(
        load_description(write(tmp_path, 'c.yaml', CONTAINER)),
        {'compose': 'false'},
        ENV,
        check_installed=False,
    )
    assert [p.label for p in plan.processes] == ['hb', 'relay']
    assert all(p.kind == 'node' for p in plan.processes)


def test_container_plugin_errors(tmp_path: Path) -> None:
    text = CONTAINER.replace("'jimi_bringup.test_nodes:Relay'", "'no_such_pkg.mod:Relay'")
    plan = resolve(load_description(write(tmp_path, 'c.yaml', text)), {}, ENV)
    assert any('no_such_pkg.mod:Relay' in p for p in plan.problems)
    text = CONTAINER.replace("'jimi_bringup.test_nodes:Relay'", "'no_colon'")
    with pytest.raises(ResolutionError, match=r'package\.module:ClassName'):
        resolve(load_description(write(tmp_path, 'c2.yaml', text)), {}, ENV)


@pytest.mark.parametrize(
    ('value', 'text'),
    [
        (True, 'true'),
        (3, '3'),
        (0.25, '0.25'),
        ('abc', 'abc'),
        ('true', "'true'"),
        ('12', "'12'"),
        ('', "''"),
        ([1.0, 2.0], '[1.0, 2.0]'),
        (['a', 'b c', 'x,y'], "['a', 'b c', 'x,y']"),
        ("it's", "it's"),
        (["it's"], "['it''s']"),
    ],
)
def test_param_value_formatting_round_trips_through_yaml(value: object, text: str) -> None:
    import yaml

    assert format_param_value(value) == text
    assert yaml.safe_load(text if text else "''") == value


def test_process_action_keeps_its_command_and_drops_empty_items(tmp_path: Path) -> None:
    path = write(
        tmp_path,
        'p.yaml',
        """
        arguments: {flag: {default: 'false'}}
        actions:
          - process:
              name: rec
              cmd: [sh, -c, 'echo hi', '$(select $(var flag) --extra)']
              required: true
              env: {A: b}
        """,
    )
    (proc,) = resolve(load_description(path), {}, {'PATH': '/usr/bin:/bin'}).processes
    assert proc.kind == 'process' and proc.cmd == ('sh', '-c', 'echo hi') and proc.required
    assert dict(proc.env) == {'A': 'b'}
    (proc,) = resolve(
        load_description(path), {'flag': 'true'}, ENV, check_installed=False
    ).processes
    assert proc.cmd[-1] == '--extra' and '--ros-args' not in proc.cmd


def test_process_action_errors(tmp_path: Path) -> None:
    with pytest.raises(DescriptionError, match=r'give both `package:` and `executable:`'):
        load_description(
            write(tmp_path, 'a.yaml', 'actions:\n  - process: {name: x, package: p}\n')
        )
    with pytest.raises(DescriptionError, match=r'give `cmd:`'):
        load_description(write(tmp_path, 'b.yaml', 'actions:\n  - process: {name: x}\n'))
    plan = resolve(
        load_description(
            write(tmp_path, 'c.yaml', 'actions:\n  - process: {name: x, cmd: nope_cmd}\n')
        ),
        {},
        {'PATH': str(tmp_path)},
    )
    assert plan.problems and "'nope_cmd' not found on PATH" in plan.problems[0]


def test_container_spec_and_plugin_loading_errors() -> None:
    from jimi_bringup.launching.container import load_plugin, parse_spec
    from jimi_bringup.test_nodes import Heartbeat

    assert load_plugin('jimi_bringup.test_nodes:Heartbeat') is Heartbeat
    with pytest.raises(ResolutionError, match='module not found'):
        load_plugin('jimi_no_such.module:X')
    with pytest.raises(ResolutionError, match="has no class 'Nope'"):
        load_plugin('jimi_bringup.test_nodes:Nope')
    with pytest.raises(ResolutionError, match='not JSON'):
        parse_spec('{')
    with pytest.raises(ResolutionError, match=r'nodes\[0\]: needs plugin, name, ros_args'):
        parse_spec('{"nodes": [{"plugin": "a:b"}]}')


def test_file_substitution_checks_existence(tmp_path: Path) -> None:
    present = params_file(tmp_path)
    assert sub('$(file $(var f))', f=str(present)) == str(present.resolve())
    assert sub('$(file $(var f))', f='') == ''
    with pytest.raises(SubstitutionError, match=r"file '/no/such' does not exist"):
        sub('$(file /no/such)')
