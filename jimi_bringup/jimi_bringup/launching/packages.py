"""Finding packages, executables and launch descriptions the way ``ros2 run`` does.

Executables live in ``<prefix>/lib/<pkg>/`` for each prefix of ``AMENT_PREFIX_PATH``
(``source env.sh`` sets it to the colcon ``install/`` overlay plus the venv). A package's share
directory is its source folder ``<workspace>/<pkg>`` when this module runs from a source
checkout (as ``env.sh`` arranges: sources first, so an edited config or launch file takes effect
without a rebuild), else ``<prefix>/share/<pkg>``.
"""

from collections.abc import Mapping
import functools
from importlib.metadata import entry_points
import importlib.util
import os
from pathlib import Path

# jimi_bringup/jimi_bringup/launching/packages.py -> the workspace root (source checkout).
WORKSPACE_ROOT = Path(__file__).resolve().parents[3]
LAUNCH_SUFFIX = '.launch.yaml'
COMPONENTS_GROUP = 'jimi_components'


def _prefixes(environ: Mapping[str, str]) -> list[Path]:
    raw = environ.get('AMENT_PREFIX_PATH', '')
    return [Path(p) for p in raw.split(os.pathsep) if p]


def find_package_share(package: str, environ: Mapping[str, str] | None = None) -> Path | None:
    """The share directory of ``package``, or None when it is nowhere to be found."""
    env = os.environ if environ is None else environ
    source = WORKSPACE_ROOT / package
    if (source / 'package.xml').is_file():
        return source
    for prefix in _prefixes(env):
        share = prefix / 'share' / package
        if (share / 'package.xml').is_file():
            return share
    return None


def find_executable(
    package: str, executable: str, environ: Mapping[str, str] | None = None
) -> Path | None:
    """``<prefix>/lib/<package>/<executable>`` of the first prefix that has it, else None."""
    env = os.environ if environ is None else environ
    for prefix in _prefixes(env):
        candidate = prefix / 'lib' / package / executable
        if candidate.is_file() and os.access(candidate, os.X_OK):
            return candidate
    return None


def plugin_importable(plugin: str) -> bool:
    """True when the module of ``package.module:ClassName`` can be found (not imported)."""
    module = plugin.split(':', 1)[0]
    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        # find_spec imports parent packages; a missing parent raises ModuleNotFoundError.
        return False


def find_component(package: str, executable: str) -> str | None:
    """The Node class (``package.module:ClassName``) behind ``package``'s ``executable``.

    The counterpart of rclcpp_components' registration: a package lists its composable nodes
    in the entry-point group ``jimi_components``, named after their executables, so a launch
    file names a node by ``pkg``/``exec`` only and the launcher can still compose it.
    """
    return _components().get((package, executable))


@functools.cache
def _components() -> dict[tuple[str, str], str]:
    """Every registered component, by (package, executable): one scan of the distributions."""
    table: dict[tuple[str, str], str] = {}
    for entry in entry_points(group=COMPONENTS_GROUP):
        table.setdefault((entry.value.split('.', 1)[0], entry.name), entry.value)
    return table


def find_launch_file(name: str, environ: Mapping[str, str] | None = None) -> Path | None:
    """A launch file by path, or by name: ``robot`` -> jimi_bringup/launch/robot.launch.yaml."""
    path = Path(name)
    if path.suffix in ('.yaml', '.yml') or os.sep in name:
        return path if path.is_file() else None
    share = find_package_share('jimi_bringup', environ)
    if share is None:
        return None
    candidate = share / 'launch' / f'{name}{LAUNCH_SUFFIX}'
    return candidate if candidate.is_file() else None


def available_launch_files(environ: Mapping[str, str] | None = None) -> list[str]:
    """Names of the launch files shipped in jimi_bringup/launch (for error messages)."""
    names: set[str] = set()
    share = find_package_share('jimi_bringup', environ)
    if share is not None and (share / 'launch').is_dir():
        files = (share / 'launch').glob(f'*{LAUNCH_SUFFIX}')
        names.update(p.name.removesuffix(LAUNCH_SUFFIX) for p in files)
    return sorted(names)
