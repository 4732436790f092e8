"""``arm_robot``: a one-shot node that arms the controller, then un-pauses the simulator.

Started last by ``jimi launch robot arm:=true``. Service names are relative, so they resolve in
the node's namespace (``namespace:=`` of robot.launch.yaml): with ``arm_driver``,
``motor_board_driver/arm`` (std_srvs/SetBool true: the real driver's boards, source:=sim_udp),
then ``centroidal_controller/arm`` (true), then, with ``unpause_simulator``,
``<simulator>/pause`` (false; ``simulator`` names the node: ``simulator`` or
``board_emulator``) right after it. Waits up to ``timeout`` s (node clock is not used: this is
about processes coming up) for every service before the first call; exits 0 when every call
succeeded, else 1 with the reason (never silently).

Before anything, it waits until each of ``ready_topics`` has a publisher, so the estimators
and controllers are all up: un-paused earlier, the simulated robot would fall while the last
of them was still importing Pinocchio (seen: no robot_state for 0.4 s).
"""

import sys
import time
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
import rclpy
from rclpy.node import Node
from std_srvs.srv import SetBool

BATCH_TYPE = 'jimi_msgs/msg/MessageBatch'  # a container's telemetry (launching/telemetry.py)


RETRY_EVERY = 5.0  # [s] an idempotent call is sent again after this long without a reply


def call(
    node: Node, client: Any, value: bool, timeout: float, idempotent: bool = False
) -> str | None:
    """Call a SetBool `client` with `value`; None on success, else the reason.

    idempotent: the request is sent again every RETRY_EVERY s until a reply or `timeout`. A
    service's reply can be lost (Fast DDS: "failed to send response (timeout)" while the
    caller's reply reader is still being matched) although the call took effect; only a call
    that does the same when repeated (setting a pause flag) may be sent twice.
    """
    deadline = time.monotonic() + timeout
    futures = []
    while True:
        futures.append(client.call_async(SetBool.Request(data=value)))
        left = deadline - time.monotonic()
        wait = min(left, RETRY_EVERY) if idempotent else left
        rclpy.spin_until_future_complete(node, futures[-1], timeout_sec=max(wait, 0.0))
        done = [f for f in futures if f.done() and f.result() is not None]
        if done or time.monotonic() >= deadline or not idempotent:
            break
        node.get_logger().warning(f'{client.srv_name}: no reply yet, calling again')
    if not done:
        return f'{client.srv_name}: no reply within {timeout:g} s'
    reply = done[0].result()
    assert reply is not None
    if not reply.success:
        return f'{client.srv_name} refused: {reply.message}'
    node.get_logger().info(f'{client.srv_name}({value}): {reply.message}')
    return None


def clients_ready(node: Node, names: list[str], timeout: float) -> tuple[list[Any], str | None]:
    """SetBool clients of `names`, each service up (else the reason, after `timeout` s)."""
    clients = [node.create_client(SetBool, name) for name in names]
    for client in clients:
        if not client.wait_for_service(timeout_sec=timeout):
            return clients, f'service {client.srv_name} not available within {timeout:g} s'
    return clients, None


def wait_for_graph(
    node: Node, topics: list[str], timeout: float, recorder: str = ''
) -> str | None:
    """Wait until every topic has a publisher (and `recorder` reads the graph's data).

    None when ready, else what is missing. Each ready topic's publisher is a node that made
    its subscriptions in the same constructor; composed nodes' readers are in-process and not
    DDS readers, so the publishers are the evidence. `recorder`: the bag recorder's node
    name, so a record:=true bag starts with the robot's first step, not after its discovery
    re-scan: it must read one of the topics, or a container's telemetry batches.
    """
    deadline = time.monotonic() + timeout
    missing = list(topics)

    def readers_of(name: str) -> set[str]:
        return {r.node_name for r in node.get_subscriptions_info_by_topic(name)}

    def recorder_reads() -> bool:
        names = [node.resolve_topic_name(t) for t in topics]
        names += [t for t, types in node.get_topic_names_and_types() if BATCH_TYPE in types]
        return any(recorder in readers_of(t) for t in names)

    while time.monotonic() < deadline:
        missing = [t for t in topics if not node.count_publishers(node.resolve_topic_name(t))]
        if recorder and not missing and not recorder_reads():
            missing = [f'reader {recorder!r}']
        if not missing:
            node.get_logger().info(f'graph ready: {", ".join(topics)}')
            return None
        time.sleep(0.1)
    return f'not up within {timeout:g} s: {missing}'


def main(args: list[str] | None = None) -> int:
    """Entry point of the ``arm_robot`` executable (exit code 0 = armed and running)."""
    rclpy.init(args=args)
    node = rclpy.create_node('arm_robot')
    try:
        timeout = float(
            node.declare_parameter(
                'timeout',
                60.0,
                ParameterDescriptor(
                    description='wait for each service and reply, s',
                    read_only=True,
                    floating_point_range=[FloatingPointRange(from_value=0.1, to_value=600.0)],
                ),
            ).value
        )
        unpause = bool(
            node.declare_parameter(
                'unpause_simulator',
                False,
                ParameterDescriptor(
                    description='also un-pause the simulator after arming', read_only=True
                ),
            ).value
        )
        simulator = str(
            node.declare_parameter(
                'simulator',
                'simulator',
                ParameterDescriptor(
                    description='the node un-paused (simulator or board_emulator)',
                    read_only=True,
                ),
            ).value
        )
        arm_driver = bool(
            node.declare_parameter(
                'arm_driver',
                False,
                ParameterDescriptor(
                    description='also arm motor_board_driver (after the controller)',
                    read_only=True,
                ),
            ).value
        )
        arm_controller = bool(
            node.declare_parameter(
                'arm_controller',
                True,
                ParameterDescriptor(
                    description='arm centroidal_controller (false: another node commands, '
                    'e.g. sysid_exciter)',
                    read_only=True,
                ),
            ).value
        )
        ready = [
            str(t)
            for t in node.declare_parameter(
                'ready_topics',
                [''],
                ParameterDescriptor(
                    description="topics that need a publisher and a subscriber first ([''] none)",
                    read_only=True,
                ),
            ).value
            if t
        ]
        recorder = str(
            node.declare_parameter(
                'recorder_node',
                '',
                ParameterDescriptor(
                    description="also wait for this node to read ready_topics ('' = none)",
                    read_only=True,
                ),
            ).value
        )
        problem = wait_for_graph(node, ready, timeout, recorder) if ready else None
        if problem is not None:
            node.get_logger().error(problem)
            return 1
        # The boards first (the controller still asks for nothing), then the controller, and
        # the simulator at once after it: an armed controller on a frozen robot runs its phase
        # machine on a state that does not move, and the robot would start from that.
        steps = [('motor_board_driver/arm', True)] if arm_driver else []
        if arm_controller:
            steps.append(('centroidal_controller/arm', True))
        if unpause:
            steps.append((f'{simulator}/pause', False))
        clients, problem = clients_ready(node, [name for name, _ in steps], timeout)
        for client, (name, value) in zip(clients, steps, strict=True):
            if problem is None:
                problem = call(node, client, value, timeout, idempotent=name.endswith('/pause'))
        for client in clients:
            node.destroy_client(client)
        if problem is not None:
            node.get_logger().error(problem)
            return 1
        return 0
    except KeyboardInterrupt:
        return 130
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main())
