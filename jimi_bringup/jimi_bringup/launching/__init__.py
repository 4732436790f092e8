"""`jimi launch`: YAML launch descriptions, their resolution and the process manager.

For programs that bring the graph up themselves (a demo, a benchmark)::

    from jimi_bringup.launching import ProcessManager, plan

    launch_plan = plan('robot', {'source': 'sim'})   # validated; raises LaunchError
    manager = ProcessManager(launch_plan.processes)
    # manager.run() blocks (in the main thread it also handles Ctrl-C / SIGTERM);
    # from another thread: manager.pids(), manager.request_shutdown('done').
"""

from collections.abc import Mapping

from jimi_bringup.launching.description import load_description
from jimi_bringup.launching.errors import LaunchError
from jimi_bringup.launching.packages import available_launch_files, find_launch_file
from jimi_bringup.launching.process_manager import ProcessManager
from jimi_bringup.launching.resolve import LaunchPlan, resolve

__all__ = ['LaunchError', 'LaunchPlan', 'ProcessManager', 'plan']


def plan(name_or_path: str, arguments: Mapping[str, str] | None = None) -> LaunchPlan:
    """The validated plan of a shipped description (``robot``) or a YAML path.

    Raises LaunchError (unknown description, bad argument, missing file, and executables or
    plugins that are not installed).
    """
    path = find_launch_file(name_or_path)
    if path is None:
        names = ', '.join(available_launch_files()) or '(none found)'
        raise LaunchError(f'no launch file {name_or_path!r} (shipped: {names})')
    result = resolve(load_description(path), dict(arguments or {}))
    if result.problems:
        raise LaunchError('cannot launch:\n  ' + '\n  '.join(result.problems))
    return result
