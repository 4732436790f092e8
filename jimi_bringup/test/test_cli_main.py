"""Verb discovery, the ament index look-ups of `jimi run`, and their error contracts (pure)."""

import importlib
import os
from pathlib import Path
import sys
import types
import uuid

import pytest

from jimi_bringup.cli import ament, main, verb_run
from jimi_bringup.cli.errors import UnknownExecutableError, UnknownPackageError


def _fake_verbs(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> types.ModuleType:
    name = f'fakeverbs_{uuid.uuid4().hex[:8]}'  # a fresh package per test (sys.modules)
    pkg = tmp_path / name
    pkg.mkdir()
    (pkg / '__init__.py').write_text('')
    (pkg / 'verb_hello_world.py').write_text(
        "HELP = 'say hello'\n"
        'def add_arguments(parser):\n'
        "    parser.add_argument('--who', default='jimi')\n"
        'def run(args):\n'
        "    print('hello', args.who)\n"
        '    return 3\n'
    )
    (pkg / 'verb_nohelp.py').write_text('def add_arguments(p): pass\ndef run(a): return 0\n')
    (pkg / 'verb_broken.py').write_text('import does_not_exist_anywhere\n')
    (pkg / 'helper.py').write_text('x = 1\n')  # not a verb
    monkeypatch.syspath_prepend(str(tmp_path))
    return importlib.import_module(name)


def test_verbs_are_discovered_from_verb_modules(tmp_path, monkeypatch, capsys) -> None:
    pkg = _fake_verbs(tmp_path, monkeypatch)
    verbs = main.discover_verbs(pkg)
    assert set(verbs) == {'hello-world', 'nohelp', 'broken'}
    assert verbs['hello-world'].module is not None
    assert 'lacks HELP' in verbs['nohelp'].problem
    assert 'does_not_exist_anywhere' in verbs['broken'].problem
    assert main.main(['hello-world', '--who', 'you'], pkg) == 3
    assert capsys.readouterr().out == 'hello you\n'
    assert main.main(['broken'], pkg) == 2
    assert 'cannot import verb_broken' in capsys.readouterr().err


def test_a_verb_imports_only_its_own_module(tmp_path, monkeypatch, capsys) -> None:
    pkg = _fake_verbs(tmp_path, monkeypatch)
    # verb_broken cannot be imported, yet `hello-world` runs without trying to import it
    assert set(main.discover_verbs(pkg, only='hello-world')) == {'hello-world'}
    assert main.main(['hello-world'], pkg) == 3
    assert f'{pkg.__name__}.verb_broken' not in sys.modules
    assert set(main.discover_verbs(pkg, only='no-such-verb')) == {
        'hello-world',
        'nohelp',
        'broken',
    }


def test_the_shipped_verbs_are_all_loadable() -> None:
    verbs = main.discover_verbs()
    assert {'run', 'topic', 'bag', 'demo'} <= set(verbs)
    for name in ('run', 'topic', 'bag', 'demo'):
        assert verbs[name].module is not None, verbs[name].problem


def test_no_verb_prints_help_and_fails(capsys) -> None:
    assert main.main([]) == 2
    assert 'usage: jimi' in capsys.readouterr().out


def _prefix(root: Path, pkg: str, exes: dict[str, bool]) -> Path:
    prefix = root / pkg
    marker = prefix / 'share' / 'ament_index' / 'resource_index' / 'packages'
    marker.mkdir(parents=True)
    (marker / pkg).write_text('')
    lib = prefix / 'lib' / pkg
    lib.mkdir(parents=True)
    for name, executable in exes.items():
        path = lib / name
        path.write_text('#!/bin/sh\necho ran "$@"\n')
        path.chmod(0o755 if executable else 0o644)
    return prefix


def test_ament_index_resolves_packages_and_executables(tmp_path) -> None:
    a = _prefix(tmp_path, 'jimi_fake', {'talker': True, 'notes.txt': False})
    b = _prefix(tmp_path, 'other_pkg', {})
    shadow = _prefix(tmp_path / 'under', 'jimi_fake', {'old': True})
    path = os.pathsep.join(map(str, (a, b, shadow)))
    assert ament.packages(path) == {'jimi_fake': a, 'other_pkg': b}  # overlay order wins
    assert set(ament.executables('jimi_fake', path)) == {'talker'}  # not the non-executable
    assert ament.executable_path('jimi_fake', 'talker', path) == a / 'lib' / 'jimi_fake' / 'talker'
    assert ament.executables('other_pkg', path) == {}


def test_unknown_package_and_executable_name_close_matches(tmp_path) -> None:
    path = str(_prefix(tmp_path, 'jimi_fake', {'talker': True, 'listener': True}))
    with pytest.raises(
        UnknownPackageError, match=r"'jimi_fak' not found.*did you mean: jimi_fake"
    ):
        ament.package_prefix('jimi_fak', path)
    with pytest.raises(
        UnknownExecutableError, match=r"no executable 'talkr' \(did you mean: talker"
    ):
        ament.executable_path('jimi_fake', 'talkr', path)
    with pytest.raises(UnknownExecutableError, match=r'its executables: listener, talker'):
        ament.executable_path('jimi_fake', 'zzz', path)


def test_run_verb_errors_exit_non_zero_with_the_message(capsys) -> None:
    assert main.main(['run', 'jimi_bringp', 'talker']) == 1
    err = capsys.readouterr().err
    assert "package 'jimi_bringp' not found" in err and 'jimi_bringup' in err
    assert main.main(['run', 'jimi_bringup', 'talkr']) == 1
    assert 'did you mean: talker' in capsys.readouterr().err


def test_run_passes_arguments_and_ros_args_through(monkeypatch) -> None:
    parser = main.build_parser(main.discover_verbs())
    args = parser.parse_args(
        ['run', 'jimi_bringup', 'talker', 'x', '--ros-args', '-p', 'rate:=5.0']
    )
    argv = verb_run.command(args)
    assert Path(argv[0]).name == 'talker' and Path(argv[0]).parent.name == 'jimi_bringup'
    assert argv[1:] == ['x', '--ros-args', '-p', 'rate:=5.0']
    seen = {}
    monkeypatch.setattr(os, 'execvp', lambda f, a: seen.update(file=f, argv=a))
    verb_run.run(args)
    assert seen['argv'] == argv and sys.stdout is not None
