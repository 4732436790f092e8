"""ROS 2 YAML launch files without processes: parsing, substitution, conditions, includes."""

from pathlib import Path
import textwrap

import pytest

from jimi_bringup.launching.description import (
    GroupDecl,
    LetDecl,
    NodeDecl,
    ProcessDecl,
    PushNamespaceDecl,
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
    assert sub('cost $5 (net)') == 'cost $5 (net)'


def test_substitution_nested_and_boolean_functions() -> None:
    assert sub('$(equals $(var source) sim)', source='sim') == 'true'
    assert sub('$(equals $(var source) sim)', source='hardware') == 'false'
    assert sub('$(equals $(var flag) true)', flag='True') == 'true'  # booleans by value
    assert sub('$(not-equals $(var a) $(var b))', a='1', b='2') == 'true'
    assert sub('$(not $(var r))', r='true') == 'false'
    assert sub('$(and true $(var r))', r='1') == 'true'
    assert sub('$(or false 0)') == 'false'
    assert sub('$(all true 1 true)') == 'true' and sub('$(any false 0 true)') == 'true'
    assert sub("$(equals 'a b' $(var s))", s='a b') == 'true'
    assert sub('$(equals "a $(var s)" "a b")', s='b') == 'true'  # substituted inside quotes


def test_if_and_eval_substitutions() -> None:
    assert sub('$(if $(var c) yes no)', c='true') == 'yes'
    assert sub('$(if $(var c) yes no)', c='false') == 'no'
    assert sub('$(if $(var c) yes)', c='false') == ''
    assert sub('$(eval "2 * $(var n) + 1")', n='3') == '7'
    assert sub('$(eval "sqrt(16)")') == '4.0'  # math's names, as launch's PythonExpression
    stamp = sub("""$(eval "time.strftime('%Y')" time)""")
    assert stamp.isdigit() and len(stamp) == 4


@pytest.mark.parametrize(
    ('text', 'match'),
    [
        ('$(var missing)', r"no launch configuration 'missing' \(an arg or a let; known: x\)"),
        ('$(bogus 1)', r'unknown substitution \$\(bogus'),
        ('$(eq a a)', r'unknown substitution \$\(eq'),  # the dialect's names are gone
        ('$(var x', r'unterminated'),
        ("$(equals 'a b)", r'unterminated'),
        ('$(env NOT_SET_ANYWHERE)', r'environment variable is not set'),
        ('$(not maybe)', r"'maybe' is not a boolean"),
        ('$(equals a)', r'takes two arguments'),
        ('$(and a b c)', r'takes two arguments \(\$\(all \.\.\.\) for more\)'),
        ('$(eval "1 +")', r'\$\(eval'),
        ('$(eval "x" no_such_module_anywhere)', r"no module 'no_such_module_anywhere'"),
    ],
)
def test_substitution_errors_name_the_problem(text: str, match: str) -> None:
    with pytest.raises(SubstitutionError, match=match):
        sub(text, x='1')


def test_has_substitution() -> None:
    assert has_substitution('$(var x)')
    assert not has_substitution('plain $5')


# -- parsing and schema ------------------------------------------------------------------


def test_parse_every_entity(tmp_path: Path) -> None:
    path = write(
        tmp_path,
        'full.launch.yaml',
        """
        # everything at once
        launch:
          - arg: {name: source, default: sim, description: data source,
                  choice: [{value: sim}, {value: hardware}]}
          - arg: {name: rate, default: '10'}
          - let: {name: doubled, value: "$(eval '2 * $(var rate)')"}
          - node:
              pkg: jimi_bringup
              exec: heartbeat
              remap: [{from: a, to: b}, {from: c, to: d}]
              respawn: 'true'
              respawn_delay: 0.5
              on_exit: shutdown
              output: screen
          - group:
              if: $(equals $(var source) sim)
              children:
                - push-ros-namespace: {namespace: ns}
                - node: {pkg: jimi_bringup, exec: relay, args: '--x 1'}
          - executable: {cmd: echo hi, name: say, sigterm_timeout: 2.0}
        """,
    )
    desc = load_description(path)
    assert desc.description == 'everything at once'
    assert list(desc.arguments) == ['source', 'rate']
    assert desc.arguments['source'].choices == ('sim', 'hardware')
    assert desc.arguments['rate'].default == '10'
    let, node, group, process = desc.actions
    assert isinstance(let, LetDecl) and let.name == 'doubled'
    assert isinstance(node, NodeDecl) and node.remappings == (('a', 'b'), ('c', 'd'))
    assert node.process.respawn == 'true' and node.process.respawn_delay == 0.5
    assert node.process.required
    assert isinstance(group, GroupDecl) and group.scoped
    push, inner = group.actions
    assert isinstance(push, PushNamespaceDecl) and push.namespace == 'ns'
    assert isinstance(inner, NodeDecl) and inner.args == '--x 1'
    assert isinstance(process, ProcessDecl) and process.process.sigterm_timeout == 2.0


@pytest.mark.parametrize(
    ('body', 'match'),
    [
        (
            'launch:\n  - node: {pkg: a, exec: b, parm: []}\n',
            r"launch\[0\]\.node: unknown attribute 'parm' \(did you mean 'param'\?\)",
        ),
        ('actions: []\n', r'one root key, `launch:`'),
        ('launch:\n  - nod: {pkg: a}\n', r"unknown entity 'nod' \(did you mean 'node'\?\)"),
        ('launch:\n  - node: {exec: b}\n', r"missing required attribute 'pkg'"),
        ('launch:\n  - node: {pkg: a}\n', r"missing required attribute 'exec'"),
        (
            'launch:\n  - node: {pkg: a, exec: b, respawn: true}\n',
            r"respawn: True must be text \(a YAML string: quote it, e\.g\. 'true'\)",
        ),
        ('launch:\n  - node: {pkg: a, exec: b, respawn_delay: 1}\n', r'must be a float'),
        ('launch:\n  - node: {pkg: a, exec: b, on_exit: restart}\n', r'allowed: shutdown'),
        ('launch:\n  - node: {pkg: a, exec: b, param: []}\n', r'non-empty list of mappings'),
        (
            'launch:\n  - node: {pkg: a, exec: b, param: [{name: x}]}\n',
            r'give `value` or nested `param`',
        ),
        (
            'launch:\n  - arg: {name: s, default: x, choice: [{value: a}, {value: b}]}\n',
            r"'x' is not one of its choices",
        ),
        ('launch:\n  - arg: {name: s, defualt: x}\n', r"unknown attribute 'defualt'"),
        ('launch:\n  - group: {children: [], if: a, unless: b}\n', r'not both'),
        (
            'launch:\n  - group: [{arg: {name: a}}]\n',
            r'`arg` a inside a group; declare launch arguments at the top level',
        ),
        ('launch: {node: {}}\n', r'expected a list of entities'),
        ('launch:\n  - node: {pkg: a, exec: b}\n    group: []\n', r'a mapping with one key'),
    ],
)
def test_schema_errors_name_file_place_and_allowed(tmp_path: Path, body: str, match: str) -> None:
    path = write(tmp_path, 'bad.launch.yaml', body)
    with pytest.raises(DescriptionError, match=match) as info:
        load_description(path)
    assert str(path) in str(info.value)


def test_invalid_yaml_and_missing_file(tmp_path: Path) -> None:
    with pytest.raises(DescriptionError, match='not valid YAML'):
        load_description(write(tmp_path, 'x.launch.yaml', 'launch: [\n'))
    with pytest.raises(DescriptionError, match='cannot read'):
        load_description(tmp_path / 'absent.launch.yaml')


# -- arguments -----------------------------------------------------------------------------


def test_cli_argument_parsing() -> None:
    assert parse_cli_arguments(['a:=1', 'b:=x:=y', 'c:=']) == {'a': '1', 'b': 'x:=y', 'c': ''}
    with pytest.raises(ArgumentError, match=r'name:=value\)'):
        parse_cli_arguments(['source=sim'])
    with pytest.raises(ArgumentError, match='given twice'):
        parse_cli_arguments(['a:=1', 'a:=2'])


SOURCE_DESC = """
launch:
  - arg:
      name: source
      default: sim_udp
      choice: [{value: sim_udp}, {value: sim}, {value: hardware}]
      description: where data comes from
  - arg: {name: needed, description: no default}
"""


def test_out_of_choice_argument_lists_the_choices(tmp_path: Path) -> None:
    desc = load_description(write(tmp_path, 'a.launch.yaml', SOURCE_DESC))
    with pytest.raises(
        ArgumentError,
        match=r"source:='typo' is not allowed; choices: "
        r'sim_udp \| sim \| hardware',
    ):
        resolve(desc, {'source': 'typo', 'needed': '1'}, ENV)


def test_unknown_and_missing_arguments(tmp_path: Path) -> None:
    desc = load_description(write(tmp_path, 'a.launch.yaml', SOURCE_DESC))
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
    text = 'launch:\n  - arg: {name: a, default: x}\n  - arg: {name: b, default: $(var a)/y}\n'
    desc = load_description(write(tmp_path, 'a.launch.yaml', text))
    assert resolve(desc, {}, ENV).arguments['b'] == 'x/y'
    assert resolve(desc, {'a': 'q'}, ENV).arguments['b'] == 'q/y'


# -- resolution: nodes, conditions, groups, includes, composition --------------------------


def node_desc(tmp_path: Path) -> Path:
    pfile = params_file(tmp_path)
    none = params_file(tmp_path, 'none.yaml')
    return write(
        tmp_path,
        'n.launch.yaml',
        f"""
        launch:
          - arg: {{name: record, default: 'false'}}
          - arg: {{name: params, default: {none}}}
          - arg: {{name: ns, default: robot}}
          - group:
              children:
                - push-ros-namespace: {{namespace: $(var ns)}}
                - node:
                    pkg: jimi_bringup
                    exec: heartbeat
                    name: beat
                    param:
                      - from: {pfile}
                      - from: $(var params)
                      - {{name: period, value: 0.5}}
                      - {{name: label, value: $(var ns)}}
                      - name: nested
                        param: [{{name: gain, value: 2}}]
                      - {{name: flag, value: '$(var record)'}}
                    remap: [{{from: heartbeat, to: /beats}}]
                    env: [{{name: FOO, value: $(var ns)}}]
                    on_exit: shutdown
                - node:
                    pkg: jimi_bringup
                    exec: relay
                    namespace: /abs
                    if: $(var record)
                - node:
                    pkg: jimi_bringup
                    exec: relay
                    name: relay2
                    unless: $(var record)
          - node: {{pkg: jimi_bringup, exec: relay, name: outside}}
        """,
    )


def test_resolved_node_command_line(tmp_path: Path) -> None:
    plan = resolve(load_description(node_desc(tmp_path)), {}, ENV)
    beat, relay2, outside = plan.processes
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
    # the group is scoped: its pushed namespace ends with it
    assert outside.nodes[0].fqn == '/outside'
    # The missing executables are problems, not errors (dry-run shows them).
    assert len(plan.problems) == 3 and 'heartbeat' in plan.problems[0]


def test_condition_switches_nodes_and_absolute_namespace(tmp_path: Path) -> None:
    plan = resolve(
        load_description(node_desc(tmp_path)), {'record': 'true'}, ENV, check_installed=False
    )
    assert [p.nodes[0].fqn for p in plan.processes] == ['/robot/beat', '/abs/relay', '/outside']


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
    with pytest.raises(ResolutionError, match=r"parameter file '' does not exist"):
        resolve(desc, {'params': ''}, ENV)


def test_parameter_file_that_is_not_a_ros_parameter_file(tmp_path: Path) -> None:
    bad = write(tmp_path, 'bad_params.yaml', 'rate: 100.0\n')
    desc = load_description(node_desc(tmp_path))
    with pytest.raises(ResolutionError, match='not a ROS 2 parameter file'):
        resolve(desc, {'params': str(bad)}, ENV)


def test_condition_must_be_boolean(tmp_path: Path) -> None:
    path = write(
        tmp_path,
        'c.launch.yaml',
        """
        launch:
          - arg: {name: x, default: maybe}
          - node: {pkg: a, exec: b, if: $(var x)}
        """,
    )
    with pytest.raises(
        SubstitutionError, match=r"launch\[1\]\.node\.if: 'maybe' is not a boolean"
    ):
        resolve(load_description(path), {}, ENV, check_installed=False)


def test_let_is_seen_after_it_and_stays_in_its_scoped_group(tmp_path: Path) -> None:
    path = write(
        tmp_path,
        'l.launch.yaml',
        """
        launch:
          - let: {name: who, value: first}
          - node: {pkg: a, exec: b, name: $(var who)}
          - group:
              children:
                - let: {name: who, value: inner}
                - node: {pkg: a, exec: b, name: $(var who)}
          - node: {pkg: a, exec: b, name: $(var who)_again}
          - group:
              scoped: false
              children:
                - let: {name: who, value: leaked}
                - push-ros-namespace: {namespace: out}
          - node: {pkg: a, exec: b, name: $(var who)}
        """,
    )
    plan = resolve(load_description(path), {}, ENV, check_installed=False)
    names = [p.nodes[0].fqn for p in plan.processes]
    assert names == ['/first', '/inner', '/first_again', '/out/leaked']


def test_duplicate_node_names_and_bad_names(tmp_path: Path) -> None:
    dup = write(
        tmp_path,
        'd.launch.yaml',
        """
        launch:
          - node: {pkg: a, exec: b, name: same}
          - node: {pkg: a, exec: c, name: same}
        """,
    )
    with pytest.raises(ResolutionError, match=r'node name /same is already used'):
        resolve(load_description(dup), {}, ENV, check_installed=False)
    bad = write(tmp_path, 'b.launch.yaml', 'launch:\n  - node: {pkg: a, exec: b-c}\n')
    with pytest.raises(ResolutionError, match='not a valid ROS node name'):
        resolve(load_description(bad), {}, ENV, check_installed=False)
    badns = write(
        tmp_path, 'ns.launch.yaml', 'launch:\n  - node: {pkg: a, exec: b, namespace: 1x}\n'
    )
    with pytest.raises(ResolutionError, match='not a valid ROS namespace'):
        resolve(load_description(badns), {}, ENV, check_installed=False)


def test_include_passes_and_inherits_arguments(tmp_path: Path) -> None:
    write(
        tmp_path,
        'child.launch.yaml',
        """
        launch:
          - arg: {name: source, default: sim, choice: [{value: sim}, {value: hardware}]}
          - arg: {name: who, default: child}
          - let: {name: inner_only, value: x}
          - node: {pkg: a, exec: b, name: $(var who), if: $(equals $(var source) hardware)}
        """,
    )
    parent = write(
        tmp_path,
        'parent.launch.yaml',
        """
        launch:
          - arg: {name: source, default: hardware, choice: [{value: sim}, {value: hardware}]}
          - group:
              children:
                - push-ros-namespace: {namespace: g}
                - include: {file: $(dirname)/child.launch.yaml, arg: [{name: who, value: named}]}
          - include: {file: child.launch.yaml, if: $(equals $(var source) sim)}
        """,
    )
    plan = resolve(load_description(parent), {}, ENV, check_installed=False)
    # source inherited (hardware) -> the child node runs, named by the include's argument.
    assert [p.nodes[0].fqn for p in plan.processes] == ['/g/named']
    assert len(plan.files) == 2
    plan = resolve(load_description(parent), {'source': 'sim'}, ENV, check_installed=False)
    assert plan.processes == []


def test_include_errors(tmp_path: Path) -> None:
    write(tmp_path, 'loop_a.launch.yaml', 'launch:\n  - include: {file: loop_b.launch.yaml}\n')
    write(tmp_path, 'loop_b.launch.yaml', 'launch:\n  - include: {file: loop_a.launch.yaml}\n')
    with pytest.raises(ResolutionError, match='include cycle'):
        resolve(load_description(tmp_path / 'loop_a.launch.yaml'), {}, ENV)
    missing = write(tmp_path, 'm.launch.yaml', 'launch:\n  - include: {file: nope.launch.yaml}\n')
    with pytest.raises(ResolutionError, match='does not exist'):
        resolve(load_description(missing), {}, ENV)
    write(tmp_path, 'kid.launch.yaml', 'launch:\n  - arg: {name: a, default: x}\n')
    wrong = write(
        tmp_path,
        'w.launch.yaml',
        "launch:\n  - include: {file: kid.launch.yaml, arg: [{name: b, value: '1'}]}\n",
    )
    with pytest.raises(ArgumentError, match=r'declares no argument\(s\) b'):
        resolve(load_description(wrong), {}, ENV)


COMPOSED = """
launch:
  - arg: {name: compose, default: 'true', choice: [{value: 'true'}, {value: 'false'}]}
  - let: {name: jimi_container, value: "$(if $(var compose) box)"}
  - node:
      pkg: jimi_bringup
      exec: heartbeat
      name: hb
      on_exit: shutdown
      sigterm_timeout: 7.0
  - node:
      pkg: jimi_bringup
      exec: relay
      respawn: 'true'
      remap: [{from: input, to: heartbeat}]
  - let: {name: jimi_container, value: ''}
  - node: {pkg: jimi_bringup, exec: relay, name: alone}
"""


def test_jimi_container_composes_the_nodes_after_it(tmp_path: Path) -> None:
    import json

    plan = resolve(load_description(write(tmp_path, 'c.launch.yaml', COMPOSED)), {}, ENV)
    box, alone = plan.processes
    assert box.kind == 'container' and box.label == 'box'
    assert box.required and box.sigint_timeout == 7.0  # a required member; its longest wait
    assert not box.respawn  # a member's respawn is for a node alone in its process
    assert box.cmd[1:3] == ('-m', CONTAINER_MODULE)
    spec = json.loads(box.cmd[3])
    assert [n['name'] for n in spec['nodes']] == ['hb', 'relay']
    assert [n['plugin'] for n in spec['nodes']] == [  # found by pkg/exec (entry points)
        'jimi_bringup.test_nodes:Heartbeat',
        'jimi_bringup.test_nodes:Relay',
    ]
    assert spec['threads'] == 0 and spec['lanes'] is True  # the suite's executor, lanes on
    assert spec['nodes'][1]['ros_args'][-2:] == ['-r', 'input:=heartbeat']
    assert alone.kind == 'node' and alone.label == 'alone'


def test_without_a_container_each_node_is_its_own_process(tmp_path: Path) -> None:
    plan = resolve(
        load_description(write(tmp_path, 'c.launch.yaml', COMPOSED)),
        {'compose': 'false'},
        ENV,
        check_installed=False,
    )
    assert [p.label for p in plan.processes] == ['hb', 'relay', 'alone']
    assert all(p.kind == 'node' for p in plan.processes)
    assert plan.processes[1].respawn and plan.processes[0].required


def test_a_node_that_is_not_composable_is_named(tmp_path: Path) -> None:
    text = COMPOSED.replace('exec: relay\n      respawn', 'exec: talker\n      respawn')
    with pytest.raises(
        ResolutionError, match=r"jimi_bringup/talker is not a composable node .*'jimi_components'"
    ):
        resolve(load_description(write(tmp_path, 'c.launch.yaml', text)), {}, ENV)


def test_container_settings_and_merge_across_an_include(tmp_path: Path) -> None:
    import json

    write(
        tmp_path,
        'kid.launch.yaml',
        """
        launch:
          - let: {name: jimi_container, value: box}
          - node: {pkg: jimi_bringup, exec: relay, on_exit: shutdown}
        """,
    )
    parent = write(
        tmp_path,
        'p.launch.yaml',
        """
        launch:
          - let: {name: jimi_container, value: box}
          - let: {name: jimi_container_lanes, value: 'false'}
          - let: {name: jimi_container_threads, value: '2'}
          - node: {pkg: jimi_bringup, exec: heartbeat}
          - include: {file: kid.launch.yaml}
        """,
    )
    (box,) = resolve(load_description(parent), {}, ENV, check_installed=False).processes
    spec = json.loads(box.cmd[3])
    assert [n['name'] for n in spec['nodes']] == ['heartbeat', 'relay']
    assert spec['threads'] == 2 and spec['lanes'] is False
    assert box.required  # the included member's on_exit: shutdown


def test_jimi_realtime_priority_reaches_the_nodes_after_it_composed_or_alone(
    tmp_path: Path,
) -> None:
    text = """
        launch:
          - node: {pkg: jimi_bringup, exec: talker, name: before}
          - let: {name: jimi_realtime_priority, value: '60'}
          - node: {pkg: jimi_bringup, exec: talker, name: device}
          - let: {name: jimi_container, value: box}
          - let: {name: jimi_realtime_priority, value: '50'}
          - node: {pkg: jimi_bringup, exec: heartbeat}
          - node: {pkg: jimi_bringup, exec: relay}
          - let: {name: jimi_container, value: ''}
          - let: {name: jimi_realtime_priority, value: '0'}
          - node: {pkg: jimi_bringup, exec: talker, name: after}
        """
    plan = resolve(load_description(write(tmp_path, 'rt.launch.yaml', text)), {}, ENV)
    env = {p.label: dict(p.env) for p in plan.processes}
    assert 'JIMI_REALTIME_PRIORITY' not in env['before']
    assert env['device']['JIMI_REALTIME_PRIORITY'] == '60'
    assert env['box']['JIMI_REALTIME_PRIORITY'] == '50'  # once, for the whole container
    assert sum(k == 'JIMI_REALTIME_PRIORITY' for k, _ in plan.processes[2].env) == 1
    assert 'JIMI_REALTIME_PRIORITY' not in env['after']  # 0: normal scheduling


@pytest.mark.parametrize('value', ['100', '-1', 'high'])
def test_a_realtime_priority_out_of_range_is_refused_naming_the_range(
    tmp_path: Path, value: str
) -> None:
    text = f"""
        launch:
          - let: {{name: jimi_realtime_priority, value: '{value}'}}
          - node: {{pkg: jimi_bringup, exec: talker}}
        """
    with pytest.raises(ResolutionError, match=r'jimi_realtime_priority'):
        resolve(load_description(write(tmp_path, 'rt.launch.yaml', text)), {}, ENV)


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


def test_executable_keeps_its_command_line(tmp_path: Path) -> None:
    path = write(
        tmp_path,
        'p.launch.yaml',
        """
        launch:
          - arg: {name: flag, default: 'false'}
          - executable:
              name: rec
              cmd: sh -c 'echo hi' $(if $(var flag) --extra)
              on_exit: shutdown
              env: [{name: A, value: b}]
        """,
    )
    (proc,) = resolve(load_description(path), {}, {'PATH': '/usr/bin:/bin'}).processes
    assert proc.kind == 'process' and proc.cmd == ('sh', '-c', 'echo hi') and proc.required
    assert dict(proc.env) == {'A': 'b'}
    (proc,) = resolve(
        load_description(path), {'flag': 'true'}, ENV, check_installed=False
    ).processes
    assert proc.cmd[-1] == '--extra' and '--ros-args' not in proc.cmd


def test_executable_errors(tmp_path: Path) -> None:
    with pytest.raises(DescriptionError, match=r"missing required attribute 'cmd'"):
        load_description(write(tmp_path, 'a.launch.yaml', 'launch:\n  - executable: {name: x}\n'))
    plan = resolve(
        load_description(
            write(tmp_path, 'c.launch.yaml', 'launch:\n  - executable: {cmd: nope_cmd}\n')
        ),
        {},
        {'PATH': str(tmp_path)},
    )
    assert plan.problems and "'nope_cmd' not found on PATH" in plan.problems[0]
    assert plan.processes[0].label == 'nope_cmd'  # no name: the command's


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
