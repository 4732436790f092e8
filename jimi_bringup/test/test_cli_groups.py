"""`jimi --help` lists the project verbs apart from the ros2-shaped ones; ros2cli finds them."""

import argparse
import importlib
from importlib.metadata import entry_points
import uuid

import pytest

from jimi_bringup.cli import main
from jimi_bringup.cli.ros2_extension import JimiCommand

PROJECT_VERBS = {'demo', 'plot', 'sysid', 'bench', 'vicon'}
ROS2_VERBS = {'run', 'topic', 'bag', 'launch', 'node', 'param', 'service'}


def test_every_shipped_verb_is_in_a_group() -> None:
    verbs = main.discover_verbs()
    groups = {name: verb.group for name, verb in verbs.items()}
    assert {n for n, g in groups.items() if g == main.PROJECT} == PROJECT_VERBS
    assert {n for n, g in groups.items() if g == main.ROS2} == ROS2_VERBS


def test_help_lists_the_two_groups_apart(capsys) -> None:
    with pytest.raises(SystemExit):
        main.main(['--help'])
    out = capsys.readouterr().out
    ros2_at, project_at = (
        out.index(main.GROUP_TITLES[main.ROS2]),
        out.index(main.GROUP_TITLES[main.PROJECT]),
    )
    ros2_part = out[ros2_at:project_at] if ros2_at < project_at else out[ros2_at:]
    project_part = out[project_at:ros2_at] if project_at < ros2_at else out[project_at:]
    for name in ROS2_VERBS:
        assert f'\n  {name} ' in ros2_part and f'\n  {name} ' not in project_part
    for name in PROJECT_VERBS:
        assert f'\n  {name} ' in project_part and f'\n  {name} ' not in ros2_part


@pytest.mark.parametrize('verb', sorted(PROJECT_VERBS | ROS2_VERBS))
def test_each_verb_prints_its_own_options(verb, capsys) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main.main([verb, '--help'])
    assert exit_info.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith(f'usage: jimi {verb}') and '-h, --help' in out


def test_an_unknown_group_is_reported_as_a_broken_verb(tmp_path, monkeypatch) -> None:
    name = f'groupverbs_{uuid.uuid4().hex[:8]}'
    pkg = tmp_path / name
    pkg.mkdir()
    (pkg / '__init__.py').write_text('')
    (pkg / 'verb_odd.py').write_text(
        "HELP = 'x'\nGROUP = 'misc'\ndef add_arguments(p): pass\ndef run(a): return 0\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    verbs = main.discover_verbs(importlib.import_module(name))
    assert verbs['odd'].module is None
    assert "GROUP 'misc'" in verbs['odd'].problem and 'project' in verbs['odd'].problem


def test_ros2cli_extension_offers_the_project_verbs_and_runs_them(capsys) -> None:
    command = JimiCommand()
    parser = argparse.ArgumentParser(prog='ros2 jimi')
    command.add_arguments(parser, 'ros2')
    with pytest.raises(SystemExit):
        parser.parse_args(['run', 'jimi_sim', 'simulator'])  # a ros2-shaped verb: not offered
    # a project verb with its own options, and its error contract (exit code, message)
    args = parser.parse_args(['sysid', '/nonexistent/bag', '-o', '/tmp/never.yaml'])
    assert command.main(parser=parser, args=args) != 0
    captured = capsys.readouterr()
    assert 'nonexistent' in captured.out + captured.err
    assert command.main(parser=parser, args=parser.parse_args([])) == 2


def test_the_ros2cli_entry_point_is_installed() -> None:
    found = {ep.name: ep for ep in entry_points(group='ros2cli.command')}
    assert 'jimi' in found, 'jimi_bringup is not built with its ros2cli.command entry point'
    assert found['jimi'].load() is JimiCommand
