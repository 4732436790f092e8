"""The composition container: several Node classes in ONE process on ONE executor.

The Python counterpart of ROS composition (``rclcpp_components``): the launcher starts
``python -m jimi_bringup.launching.container SPEC_JSON`` with SPEC_JSON =
``{"name": ..., "threads": N, "nodes": [{"plugin": "pkg.module:Class", "name": ...,
"ros_args": [...]}]}`` (N > 0: a MultiThreadedExecutor of N threads; 0 or absent: the
suite's executor, jimi_common.executor, by default the EventsExecutor).

Plugin contract: ``Class(**kwargs)`` forwards its keyword arguments to ``rclpy.node.Node``
(``super().__init__('default_name', **kwargs)``). The container passes ``cli_args`` (the node's
own ``--ros-args -r __node:=... --params-file ... -p ... -r ...``), so each node keeps its name,
namespace, parameters and remappings exactly as when it runs alone.

With ``"intra_process": true`` (the default) the container installs the intra-process bus
(jimi_common/intra_process.py) before building its nodes: their high-rate topics are then
handed from node to node in the publishing thread, and reach DDS only for subscribers outside
the process. The container's own node (named after it) sends every such message in batches
on ``<name>/telemetry`` for a recorder (telemetry.py) and reports the bus on ``diagnostics``.
With ``"lanes": true`` (the default) the heavy subscriptions (lane CONTROL, MONITOR: the state
estimators and the controller) run on the container's I/O loop after the fast path, on the
newest message (intra_process.py); ``false`` runs every callback in the publishing call (a
lockstep simulation then waits for the whole chain, not only for the torque loops).
"""

from collections.abc import Sequence
import importlib
import json
import sys
from typing import Any

from jimi_bringup.launching.errors import ResolutionError
from jimi_common import realtime

# With two threads wanting the GIL, CPython hands it over every switch interval (5 ms by
# default): a board STATUS arriving while the executor thread runs Python would wait that long
# for the I/O thread. 0.5 ms bounds the wait at a small cost per switch.
GIL_SWITCH_INTERVAL = 5e-4  # [s]


def load_plugin(plugin: str) -> type:
    """The class named by ``package.module:ClassName`` (ResolutionError when it is not)."""
    module_name, sep, class_name = plugin.partition(':')
    if not sep or not module_name or not class_name:
        raise ResolutionError(f'plugin {plugin!r} is not of the form package.module:ClassName')
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        raise ResolutionError(f'plugin {plugin!r}: module not found ({exc})') from None
    cls = getattr(module, class_name, None)
    if not isinstance(cls, type):
        raise ResolutionError(f'plugin {plugin!r}: {module_name} has no class {class_name!r}')
    return cls


def parse_spec(text: str) -> dict[str, Any]:
    """Validate the container's JSON spec (ResolutionError naming what is wrong)."""
    try:
        spec = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ResolutionError(f'container spec is not JSON: {exc}') from None
    if not isinstance(spec, dict) or not isinstance(spec.get('nodes'), list):
        raise ResolutionError('container spec: expected {"name": ..., "nodes": [...]}')
    for i, entry in enumerate(spec['nodes']):
        if not isinstance(entry, dict) or not {'plugin', 'name', 'ros_args'} <= set(entry):
            raise ResolutionError(f'container spec nodes[{i}]: needs plugin, name, ros_args')
    return spec


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: ``python -m jimi_bringup.launching.container SPEC_JSON``."""
    args = list(sys.argv[1:] if argv is None else argv)
    if len(args) != 1:
        print('usage: python -m jimi_bringup.launching.container SPEC_JSON', file=sys.stderr)
        return 2
    try:
        spec = parse_spec(args[0])
        classes = [load_plugin(entry['plugin']) for entry in spec['nodes']]
        realtime.requested()
    except (ResolutionError, ValueError) as exc:
        print(f'container: {exc}', file=sys.stderr)
        return 2

    import rclpy
    from rclpy.executors import ExternalShutdownException

    from jimi_common import heap
    from jimi_common.executor import enter_realtime, make_executor, spin

    rclpy.init()
    threads = int(spec.get('threads', 0))
    intra = bool(spec.get('intra_process', True))
    nodes: list[Any] = []
    try:
        if intra:
            from jimi_common import intra_process, io_loop

            sys.setswitchinterval(GIL_SWITCH_INTERVAL)
            bus = intra_process.install(rclpy.get_default_context())
            loop = io_loop.install(rclpy.get_default_context())
            if spec.get('lanes', True):  # CONTROL, MONITOR lanes after the fast path
                loop.set_background(bus.run_pending)
                bus.set_runner(loop.wake)
        for entry, cls in zip(spec['nodes'], classes, strict=True):
            node = cls(cli_args=list(entry['ros_args']))
            nodes.append(node)
            print(
                f'container {spec.get("name", "")}: loaded {entry["plugin"]} as '
                f'{node.get_fully_qualified_name()}',
                flush=True,
            )
        if intra:
            intra_process.finalize(rclpy.get_default_context())
            nodes.append(
                _container_node(spec.get('name') or 'container', spec.get('namespace', '/'), bus)
            )
        if threads:  # asked for: a MultiThreadedExecutor of that many threads
            executor = make_executor('multi', threads=threads)
            for node in nodes:
                executor.add_node(node)
            heap.settle()
            enter_realtime(nodes)
            executor.spin()
        else:
            spin(*nodes)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if intra:
            bus.close()
            loop.stop()
        for node in reversed(nodes):
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


def _container_node(name: str, namespace: str, bus: Any) -> Any:
    """The container's own node: telemetry batches and the bus's diagnostics."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from rclpy.node import Node

    from jimi_bringup.launching.telemetry import Telemetry

    class ContainerNode(Node):
        def __init__(self) -> None:
            super().__init__(name, namespace=namespace)
            self.telemetry = Telemetry(self, bus)
            self.diag_pub = self.create_publisher(DiagnosticArray, 'diagnostics', 10)
            self.create_timer(1.0, self.diagnostics)

        def diagnostics(self) -> None:
            array = DiagnosticArray()
            array.header.stamp = self.get_clock().now().to_msg()
            errors = 0
            status = DiagnosticStatus(name=f'{name}: intra-process bus', hardware_id=name)
            for topic, counts in bus.report().items():
                errors += counts['errors']
                value = ', '.join(f'{k} {v}' for k, v in counts.items())
                status.values.append(KeyValue(key=topic, value=value))
            for key, value in self.telemetry.report().items():
                status.values.append(KeyValue(key=f'telemetry {key}', value=str(value)))
            status.values.append(KeyValue(key='scheduling', value=realtime.policy()))
            status.level = DiagnosticStatus.ERROR if errors else DiagnosticStatus.OK
            status.message = f'{errors} callback errors' if errors else 'ok'
            array.status.append(status)
            self.diag_pub.publish(array)

        def destroy_node(self) -> None:
            self.telemetry.close()  # its thread first
            super().destroy_node()

    return ContainerNode()


if __name__ == '__main__':
    sys.exit(main())
