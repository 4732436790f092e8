"""The package graph reads top-down, and every package.xml declares what its code imports.

The layers (CONTRIBUTING.md, "Package graph"): interfaces and plumbing at the bottom, the robot
description and the hardware contract above them, the driver, estimator and controller on
those, the simulator beside the driver (it shares the hardware contract, never the driver),
bringup on top. A module that imports a package its layer must not see fails here, as does an
import whose package.xml entry is missing, so that `rosdep install` on a full ROS install
brings everything a node needs.
"""

from __future__ import annotations

import ast
from pathlib import Path
import re
import sys
import xml.etree.ElementTree as ET

import pytest

ROOT = Path(__file__).resolve().parents[2]

# What each package's own code (pkg/pkg/**.py) may import of the suite. Tests may import more
# (as test_depend), provided that the graph of run and test dependencies stays acyclic.
ALLOWED: dict[str, set[str]] = {
    'jimi_msgs': set(),
    'jimi_common': set(),
    'jimi_description': set(),
    'jimi_hardware': set(),
    'jimi_driver': {'jimi_msgs', 'jimi_common', 'jimi_description', 'jimi_hardware'},
    'jimi_estimator': {'jimi_msgs', 'jimi_common', 'jimi_description'},
    'jimi_control': {'jimi_msgs', 'jimi_common', 'jimi_description'},
    'jimi_sim': {'jimi_msgs', 'jimi_common', 'jimi_description', 'jimi_hardware', 'jimi_control'},
    'jimi_bringup': {
        'jimi_msgs',
        'jimi_common',
        'jimi_description',
        'jimi_hardware',
        'jimi_driver',
        'jimi_estimator',
        'jimi_control',
        'jimi_sim',
    },
}

# Python module -> rosdep key. None: no rosdep key exists (ros/rosdistro rosdep/*.yaml); the
# pip requirement named beside it must then be pinned in requirements/.
THIRD_PARTY: dict[str, str | None] = {
    'numpy': 'python3-numpy',
    'scipy': 'python3-scipy',
    'yaml': 'python3-yaml',
    'matplotlib': 'python3-matplotlib',
    'numba': 'python3-numba',
    'pinocchio': 'pinocchio',
    'filterpy': 'python3-filterpy-pip',
    'rosbags': 'python3-rosbags-pip',
    'mcap_ros2': 'mcap-ros2-support',
    'tqdm': 'python3-tqdm',
    'sympy': 'python3-sympy',
    'hypothesis': 'python3-hypothesis',
    'pytest': 'python3-pytest',
    'osqp': None,
    'mcap': None,
    'foxglove': None,
    'pyvicon_datastream': None,
}
PIP_NAMES = {
    'osqp': 'osqp',
    'mcap': 'mcap',
    'foxglove': 'foxglove-sdk',
    'pyvicon_datastream': 'pyvicon-datastream',
}
# Imported only inside try/except ImportError, named in the node's error when missing.
OPTIONAL = {'pyvicon_datastream'}
ROS_MODULE = re.compile(
    r'^(rclpy|ros2cli|ament_index_python|rosidl_parser|rcl_interfaces|builtin_interfaces|\w+_(msgs|srvs))$'
)

PACKAGES = sorted(p.parent.name for p in ROOT.glob('jimi_*/package.xml'))


def _imports(folder: Path) -> dict[str, set[str]]:
    """Top-level module -> the files that import it (every import, lazy ones included)."""
    local = {f.stem for f in folder.glob('*.py')}
    found: dict[str, set[str]] = {}
    for file in sorted(folder.rglob('*.py')):
        for node in ast.walk(ast.parse(file.read_text(), str(file))):
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            else:
                continue
            for name in names:
                top = name.split('.')[0]
                if top not in sys.stdlib_module_names and top not in local:
                    found.setdefault(top, set()).add(str(file.relative_to(ROOT)))
    return found


def _depends(package: str) -> dict[str, set[str]]:
    """package.xml dependency keys by kind: 'run' (depend, exec_depend) and 'test'."""
    root = ET.parse(ROOT / package / 'package.xml').getroot()
    run = {e.text or '' for tag in ('depend', 'exec_depend') for e in root.iter(tag)}
    test = {e.text or '' for e in root.iter('test_depend')}
    return {'run': run, 'test': test}


def _key(module: str) -> str | None:
    if module.startswith('jimi_') or ROS_MODULE.match(module):
        return module
    if module not in THIRD_PARTY:
        raise AssertionError(f'{module!r} is not in THIRD_PARTY: add its rosdep key (or None)')
    return THIRD_PARTY[module]


def _code_imports(package: str) -> dict[str, set[str]]:
    found = _imports(ROOT / package / package)
    found.pop(package, None)
    return found


@pytest.mark.parametrize('package', PACKAGES)
def test_code_imports_only_the_layers_below(package: str) -> None:
    suite = {m: files for m, files in _code_imports(package).items() if m.startswith('jimi_')}
    wrong = {m: sorted(files) for m, files in suite.items() if m not in ALLOWED[package]}
    assert not wrong, f'{package} must not import {wrong} (allowed: {sorted(ALLOWED[package])})'


@pytest.mark.parametrize('package', PACKAGES)
def test_package_xml_declares_every_import(package: str) -> None:
    declared = _depends(package)
    missing = []
    for module, files in sorted(_code_imports(package).items()):
        key = _key(module)
        if key is not None and key not in declared['run'] and module not in OPTIONAL:
            missing.append(f'exec_depend {key} ({module}, {sorted(files)[0]})')
    tests = _imports(ROOT / package / 'test')
    tests.pop(package, None)
    for module, files in sorted(tests.items()):
        key = _key(module)
        if key is not None and key not in declared['run'] | declared['test']:
            if module not in OPTIONAL:
                missing.append(f'test_depend {key} ({module}, {sorted(files)[0]})')
    assert not missing, f'{package}/package.xml lacks: {missing}'


def test_modules_without_a_rosdep_key_are_pinned_in_requirements() -> None:
    pinned = set()
    for file in (ROOT / 'requirements').glob('*.txt'):
        for line in file.read_text().splitlines():
            match = re.match(r'^([A-Za-z0-9_.-]+)==', line.strip())
            if match:
                pinned.add(match.group(1).lower())
    unpinned = [m for m, key in THIRD_PARTY.items() if key is None and PIP_NAMES[m] not in pinned]
    unpinned = [m for m in unpinned if m not in OPTIONAL]
    assert not unpinned, f'no rosdep key and not pinned in requirements/: {unpinned}'


def test_bringup_declares_every_package_it_launches() -> None:
    text = '\n'.join(f.read_text() for f in (ROOT / 'jimi_bringup' / 'launch').glob('*.yaml'))
    launched = set(re.findall(r'(?:package|pkg): *(jimi_\w+)', text))
    launched |= set(re.findall(r'find-pkg-share (jimi_\w+)', text))
    launched.discard('jimi_bringup')
    assert launched, 'no package found in the launch files: the pattern is out of date'
    missing = launched - _depends('jimi_bringup')['run']
    assert not missing, f'jimi_bringup launches {sorted(missing)} without an exec_depend'


def test_the_declared_suite_graph_is_acyclic_and_within_the_layers() -> None:
    edges = {}
    for package in PACKAGES:
        deps = _depends(package)
        run = {d for d in deps['run'] if d.startswith('jimi_')}
        assert run <= ALLOWED[package], f'{package} declares {sorted(run - ALLOWED[package])}'
        edges[package] = run | {d for d in deps['test'] if d.startswith('jimi_')}
    # colcon orders packages by every dependency kind: a cycle through a test_depend breaks it
    state: dict[str, int] = {}

    def visit(node: str, path: list[str]) -> None:
        if state.get(node) == 1:
            raise AssertionError(f'dependency cycle: {" -> ".join([*path, node])}')
        if state.get(node) == 2:
            return
        state[node] = 1
        for nxt in sorted(edges.get(node, ())):
            visit(nxt, [*path, node])
        state[node] = 2

    for package in PACKAGES:
        visit(package, [])
