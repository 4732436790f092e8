"""The simulator node in a private context: topics of the swap, ground truth, services."""

import itertools
import threading
import time

import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, QoSReliabilityPolicy, qos_profile_sensor_data

pytest.importorskip('jimi_msgs.msg')
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool

from jimi_msgs.msg import ActuatorCommand, ActuatorState, ContactEvent, RobotState
from jimi_msgs.srv import Calibrate, Push, Reset, Step
from jimi_sim.simulator_node import SimulatorNode

RELIABLE = QoSProfile(depth=50, reliability=QoSReliabilityPolicy.RELIABLE)


@pytest.fixture
def running(ros_domain_id):
    context = Context()
    rclpy.init(context=context)
    node = SimulatorNode(
        context=context,
        parameter_overrides=[
            Parameter('real_time_factor', value=0.0),  # as fast as possible
            Parameter('ground_truth_state', value=True),
            Parameter('initial_state', value='drop'),
            Parameter('status_loss', value=0.0),
        ],
    )
    client = rclpy.create_node('sim_test_client', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    executor.add_node(client)
    thread = threading.Thread(target=executor.spin, daemon=True)
    thread.start()
    yield node, client
    executor.shutdown(timeout_sec=5.0)
    thread.join(timeout=5.0)
    node.destroy_node()
    client.destroy_node()
    rclpy.try_shutdown(context=context)


def _collect(client, kind, topic, qos):
    box = []
    client.create_subscription(kind, topic, box.append, qos)
    return box


def _wait(predicate, timeout=30.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(0.05)
    return False


def _call(client, kind, name, request, timeout=20.0):
    cli = client.create_client(kind, name)
    assert cli.wait_for_service(timeout_sec=timeout)
    future = cli.call_async(request)
    assert _wait(future.done, timeout)
    return future.result()


def test_publishes_the_driver_and_bridge_topics_and_ground_truth(running):
    _, client = running
    sd = qos_profile_sensor_data
    states = _collect(client, ActuatorState, 'actuators/knee/state', sd)
    joints = _collect(client, JointState, 'joint_states', sd)
    poses = _collect(client, PoseStamped, 'vicon/body/pose', sd)
    truth = _collect(client, RobotState, 'robot_state', sd)
    clocks = _collect(client, Clock, '/clock', RELIABLE)
    events = _collect(client, ContactEvent, 'simulator/ground_truth/contact_events', RELIABLE)
    diagnostics = _collect(client, DiagnosticArray, 'diagnostics', RELIABLE)
    # The sim runs as fast as it can from construction: its first drop can touch down before
    # these subscriptions match. Drop again, paused, once they have, and judge that drop.
    assert _wait(lambda: client.count_publishers('simulator/ground_truth/contact_events') > 0)
    assert _call(client, SetBool, 'simulator/pause', SetBool.Request(data=True)).success
    time.sleep(0.2)  # the messages of the first drop still in flight arrive before the clear
    assert _call(client, Reset, 'simulator/reset', Reset.Request(initial_state='drop')).success
    for box in (states, joints, poses, truth, clocks, events):
        box.clear()
    assert _call(client, SetBool, 'simulator/pause', SetBool.Request(data=False)).success
    assert _wait(lambda: len(states) > 20 and len(poses) > 5 and len(truth) > 20 and events)
    assert _wait(lambda: len(diagnostics) > 0, timeout=10.0)
    values = {kv.key: kv.value for kv in diagnostics[-1].status[0].values}
    assert float(values['real_time_factor_achieved']) >= 0.0 and int(values['steps']) > 0
    assert states[-1].name == 'knee' and states[-1].calibrated
    assert list(joints[-1].name) == ['hip', 'knee']
    assert poses[-1].header.frame_id == 'world'
    assert truth[-1].status_flags & RobotState.STATUS_GROUND_TRUTH
    assert events[0].kind_name == 'TOUCHDOWN' and events[0].impulse_z > 0.0
    stamps = [c.clock.sec + c.clock.nanosec * 1e-9 for c in clocks]
    assert all(b >= a for a, b in itertools.pairwise(stamps))


def test_commands_pause_step_reset_and_push(running):
    node, client = running
    pub = client.create_publisher(ActuatorCommand, 'actuators/knee/command', 1)
    assert _call(client, SetBool, 'simulator/pause', SetBool.Request(data=True)).success
    t0 = node.runner.sim.t
    res = _call(client, Step, 'simulator/step', Step.Request(steps=25))
    assert res.success and res.sim_time == pytest.approx(t0 + 0.025)
    msg = ActuatorCommand(name='knee', mode=ActuatorCommand.MODE_VOLTAGE, setpoint=10.0)
    assert _wait(lambda: pub.get_subscription_count() > 0)
    pub.publish(msg)
    assert _wait(lambda: node.runner.counters.commands > 0)
    _call(client, Step, 'simulator/step', Step.Request(steps=1))
    assert node.runner.sim.actuator_truth('knee').applied_voltage == pytest.approx(10.0)
    bad = ActuatorCommand(name='knee', mode=7, setpoint=1.0)
    pub.publish(bad)
    assert _wait(lambda: node.runner.counters.rejected_commands == 1)
    push = Push.Request(force_x=5.0, force_z=0.0, duration=0.0, start_delay=0.0)
    assert _call(client, Push, 'simulator/push', push).success
    refused = Push.Request(force_x=5.0, duration=-1.0)
    assert not _call(client, Push, 'simulator/push', refused).success
    assert not _call(client, Reset, 'simulator/reset', Reset.Request(initial_state='moon')).success
    assert _call(client, Reset, 'simulator/reset', Reset.Request(initial_state='standing')).success
    assert node.runner.sim.t == 0.0 and node.runner.sim.in_contact
    # the driver's services exist too: its clients work unchanged in the topic swap
    assert _call(client, SetBool, 'motor_board_driver/arm', SetBool.Request(data=False)).success
    assert not any(b.safety.armed for b in node.runner.boards.values())
    cal = _call(client, Calibrate, 'motor_board_driver/calibrate', Calibrate.Request())
    assert cal.success and list(cal.joint_offsets) == [0.0, 0.0]
