"""The results page is rendered from `jimi bench --json` output, naming the run and every
benchmark's command; malformed results are refused with a clear error."""

import json
from pathlib import Path
import subprocess
import sys

import pytest

from jimi_bringup.cli import main
from jimi_bringup.cli.bench_page import merge, render
from jimi_bringup.cli.errors import CliError

ROOT = Path(__file__).resolve().parents[2]
RESULTS = {
    '_run': {
        'date': '2026-12-22 13:40',
        'machine': {'cpu_count': 2, 'processor': 'AMD EPYC'},
        'command': 'jimi bench --json',
    },
    'cpu_budget': {
        'command': 'python bench/cpu_budget.py --json',
        'cpu_us_per_period': {
            'reference': {'robot_state': 838.25},
            'fast': {'robot_state': 285.8},
        },
        'fallen': False,
        'wall_s': 31.4,
    },
    'sim_rtf': {'error': 'exit 1 | see log', 'stderr_tail': ['Traceback ...']},
}


def test_page_names_the_run_every_command_and_flattens_the_figures() -> None:
    page = render(RESULTS)
    assert page.startswith('# Benchmark results')
    assert 'do not edit by hand' in page
    assert (
        'Run: 2026-12-22 13:40 UTC, `jimi bench --json`, on cpu_count 2, processor AMD EPYC.'
        in page
    )
    assert 'Command: `python bench/cpu_budget.py --json`' in page
    assert '| cpu_us_per_period.reference.robot_state | 838.2 |' in page
    assert '| cpu_us_per_period.fast.robot_state | 285.8 |' in page
    assert '| fallen | False |' in page
    # a failed benchmark is shown, with its escaped message, not dropped
    assert '## sim_rtf' in page and '**Failed:** exit 1 \\| see log' in page
    assert 'Command: `python bench/sim_rtf.py --json`' in page  # the default command


def test_results_without_the_run_entry_are_refused() -> None:
    with pytest.raises(CliError, match="no '_run' entry with date, machine and command"):
        render({'cpu_budget': {'fallen': False}})
    with pytest.raises(CliError, match="benchmark 'x': expected an object"):
        render({'_run': RESULTS['_run'], 'x': 3})


def test_jimi_bench_page_writes_the_page_and_reports_bad_files(tmp_path, capsys) -> None:
    results = tmp_path / 'r.json'
    results.write_text(json.dumps(RESULTS))
    page = tmp_path / 'BENCHMARKS.md'
    assert main.main(['bench', '--page', str(page), '--from', str(results)]) == 0
    assert page.read_text() == render(RESULTS)
    (tmp_path / 'bad.json').write_text('{not json')
    assert main.main(['bench', '--page', str(page), '--from', str(tmp_path / 'bad.json')]) == 1
    assert 'is not JSON' in capsys.readouterr().err
    assert main.main(['bench', '--page', str(page)]) == 1
    assert '--page needs --from' in capsys.readouterr().err


def test_run_all_json_carries_the_run_and_each_command() -> None:
    """bench/run_all.py --json --quick on one short benchmark: the page renders from it."""
    out = subprocess.run(
        [sys.executable, str(ROOT / 'bench' / 'run_all.py'), '--json', '--quick',
         '--only', 'control_steps'],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr[-2000:]
    results = json.loads(out.stdout)
    assert set(results['_run']) == {'date', 'machine', 'command'}
    assert results['_run']['machine']['cpu_count'] >= 1
    # --quick reaches only the scripts that take it
    assert results['control_steps']['command'].startswith('python bench/control_steps.py --json')
    assert '## control_steps' in render(results)


def _part(date: str, command: str, machine: dict, **benchmarks) -> dict:
    return {'_run': {'date': date, 'machine': machine, 'command': command}, **benchmarks}


def test_later_results_replace_the_benchmarks_they_ran_again_and_the_run_names_each_part(
    tmp_path,
) -> None:
    machine = RESULTS['_run']['machine']
    full = _part('2026-12-22 13:40', 'jimi bench --json', machine, a={'x': 1.0}, b={'y': 2.0})
    again = _part('2026-12-23 10:00', 'jimi bench --json --only b', machine, b={'y': 3.0})
    merged = merge([full, again])
    assert merged['a'] == {'x': 1.0} and merged['b'] == {'y': 3.0}
    assert merged['_run']['date'] == '2026-12-23 10:00'
    assert merged['_run']['command'] == (
        'a: jimi bench --json at 2026-12-22 13:40 UTC; '
        'b: jimi bench --json --only b at 2026-12-23 10:00 UTC'
    )
    # a part whose every benchmark ran again later is no longer named
    assert 'only b' not in merge([again, full])['_run']['command']
    files = []
    for k, part in enumerate((full, again)):
        files.append(tmp_path / f'{k}.json')
        files[-1].write_text(json.dumps(part))
    page, out = tmp_path / 'BENCHMARKS.md', tmp_path / 'merged.json'
    argv = ['bench', '--page', str(page), '--from', *map(str, files), '--merged', str(out)]
    assert main.main(argv) == 0
    assert json.loads(out.read_text()) == merged
    assert page.read_text() == render(merged)


def test_a_merged_file_merged_again_names_only_the_runs_still_on_the_page() -> None:
    machine = RESULTS['_run']['machine']
    full = _part('2026-12-22 13:40', 'jimi bench --json', machine, a={'x': 1.0}, b={'y': 2.0})
    again = _part('2026-12-23 10:00', 'jimi bench --json --only b', machine, b={'y': 3.0})
    third = _part('2026-12-24 09:00', 'jimi bench --json --only b', machine, b={'y': 4.0})
    merged = merge([merge([full, again]), third])
    assert merged['b'] == {'y': 4.0}
    assert merged['_run']['command'] == (
        'a: jimi bench --json at 2026-12-22 13:40 UTC; '
        'b: jimi bench --json --only b at 2026-12-24 09:00 UTC'
    )
    assert [p['benchmarks'] for p in merged['_run']['parts']] == [['a'], ['b']]
    assert merge([merged])['_run'] == merged['_run']  # merging alone changes nothing


def test_results_of_two_machines_are_not_merged() -> None:
    one = _part('2026-12-22 13:40', 'jimi bench --json', {'cpu_count': 2}, a={'x': 1.0})
    other = _part('2026-12-23 10:00', 'jimi bench --json', {'cpu_count': 8}, a={'x': 2.0})
    with pytest.raises(CliError, match='one page holds the figures of one machine'):
        merge([one, other])
    with pytest.raises(CliError, match="part 2 has no '_run' entry"):
        merge([one, {'a': {'x': 1.0}}])
