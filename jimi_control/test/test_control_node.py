"""centroidal_controller and hyposea_torque_controller in a private ROS context."""

import time

import numpy as np
import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data
from std_srvs.srv import SetBool

from jimi_control.centroidal_controller_node import CentroidalControllerNode
from jimi_control.conversions import estimate_to_thesis
from jimi_control.hyposea_torque_controller_node import HypoSeaTorqueControllerNode
from jimi_description.model import thesis_to_model
from jimi_description.params import load_robot
from jimi_msgs.msg import (  # type: ignore[attr-defined]
    ActuatorCommand,
    ActuatorState,
    ControllerStatus,
    JointTorqueCommand,
    RobotState,
)


@pytest.fixture
def context(ros_domain_id):
    ctx = Context()
    rclpy.init(context=ctx, domain_id=ros_domain_id)
    yield ctx
    rclpy.try_shutdown(context=ctx)


def _spin_until(executor, cond, timeout=10.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end and not cond():
        executor.spin_once(timeout_sec=0.01)
    return cond()


def test_controller_node_arms_and_publishes_torques_and_status(context):
    robot = load_robot('design')
    ctrl = CentroidalControllerNode(context=context)
    peer = rclpy.create_node('peer', context=context)
    ex = SingleThreadedExecutor(context=context)
    ex.add_node(ctrl)
    ex.add_node(peer)
    torques, statuses = [], []
    peer.create_subscription(
        JointTorqueCommand, 'joint_torque_command', torques.append, qos_profile_sensor_data
    )
    peer.create_subscription(ControllerStatus, 'controller/status', statuses.append, 10)
    state_pub = peer.create_publisher(RobotState, 'robot_state', qos_profile_sensor_data)
    q = thesis_to_model(-0.45, 0.45, 0.0, 0.0, 0.1, robot)

    def publish_state():
        msg = RobotState()
        for k, x in estimate_to_thesis(q, np.zeros(5), robot).items():
            setattr(msg, k, x)
        msg.contact = RobotState.CONTACT_FLIGHT
        msg.header.stamp = ctrl.get_clock().now().to_msg()
        state_pub.publish(msg)

    # no state yet: status reports, but no torque command (it would answer no state)
    assert _spin_until(ex, lambda: len(statuses) > 5)
    assert torques == []
    peer.create_timer(0.002, publish_state)
    assert _spin_until(ex, lambda: len(torques) > 5)
    assert statuses[-1].safety_state == ControllerStatus.SAFETY_DISARMED
    client = peer.create_client(SetBool, 'centroidal_controller/arm')
    assert client.wait_for_service(timeout_sec=5.0)
    future = client.call_async(SetBool.Request(data=True))
    assert _spin_until(ex, future.done)
    assert future.result().success
    n = len(statuses)
    assert _spin_until(
        ex,
        lambda: (
            len(statuses) > n + 5 and statuses[-1].safety_state == ControllerStatus.SAFETY_ARMED
        ),
    ), statuses[-1].safety_reason
    assert torques and list(torques[-1].name) == ['hip', 'knee']
    assert all(np.isfinite(torques[-1].torque))
    # re-tuning: a valid value is taken, an out-of-range one refused with its range
    ok = ctrl.set_parameters([Parameter('K_R', value=4000.0)])[0]
    bad = ctrl.set_parameters([Parameter('K_R', value=-5.0)])[0]
    assert ok.successful and not bad.successful
    assert ctrl.core.latest_gains.K_R == 4000.0
    # the control thread swaps the queued set in at its next step
    assert _spin_until(ex, lambda: ctrl.core.gains.K_R == 4000.0)
    ex.shutdown()
    ctrl.destroy_node()
    peer.destroy_node()


def test_torque_node_turns_a_torque_command_into_a_voltage(context):
    node = HypoSeaTorqueControllerNode(context=context)
    peer = rclpy.create_node('peer2', context=context)
    ex = SingleThreadedExecutor(context=context)
    ex.add_node(node)
    ex.add_node(peer)
    cmds = []
    peer.create_subscription(
        ActuatorCommand, 'actuators/knee/command', cmds.append, qos_profile_sensor_data
    )
    tau_pub = peer.create_publisher(
        JointTorqueCommand, 'joint_torque_command', qos_profile_sensor_data
    )
    st_pub = peer.create_publisher(ActuatorState, 'actuators/knee/state', qos_profile_sensor_data)

    def tick():
        now = node.get_clock().now().to_msg()
        tau = JointTorqueCommand(name=['hip', 'knee'], torque=[0.0, 30.0])
        tau.header.stamp = now
        tau_pub.publish(tau)
        st = ActuatorState(name='knee', bus_voltage=42.0, rotor_velocity=0.0)
        st.header.stamp = now
        st_pub.publish(st)

    peer.create_timer(0.005, tick)
    assert _spin_until(ex, lambda: any(c.mode == ActuatorCommand.MODE_VOLTAGE for c in cmds))
    last = next(c for c in reversed(cmds) if c.mode == ActuatorCommand.MODE_VOLTAGE)
    assert last.setpoint > 0.0  # positive torque from zero deflection: drive forward
    assert abs(last.setpoint) <= 0.95 * 42.0
    ex.shutdown()
    node.destroy_node()
    peer.destroy_node()


def test_the_exciter_publishes_guarded_torques_and_stops_for_good_on_estop(context):
    """sysid_exciter: zero torque without actuator states, the multisine once they come, cut
    at the joint range (and counted on diagnostics), zero for good after an e-stop."""
    from diagnostic_msgs.msg import DiagnosticArray
    from std_msgs.msg import Bool

    from jimi_common import qos
    from jimi_control.sysid_exciter_node import SysIdExciterNode

    node = SysIdExciterNode(
        context=context,
        parameter_overrides=[Parameter('fade', value=0.0), Parameter('duration', value=60.0)],
    )
    peer = rclpy.create_node('exciter_peer', context=context)
    ex = SingleThreadedExecutor(context=context)
    ex.add_node(node)
    ex.add_node(peer)
    torques, diags = [], []
    peer.create_subscription(
        JointTorqueCommand, 'joint_torque_command', torques.append, qos_profile_sensor_data
    )
    peer.create_subscription(DiagnosticArray, 'diagnostics', diags.append, 10)
    pubs = {
        n: peer.create_publisher(ActuatorState, f'actuators/{n}/state', qos_profile_sensor_data)
        for n in ('hip', 'knee')
    }
    estop = peer.create_publisher(Bool, 'estop', qos.LATCHED)
    assert _spin_until(ex, lambda: len(torques) > 20)
    assert all(list(m.torque) == [0.0, 0.0] for m in torques)  # no state: nothing moves
    hip_angle = [0.0]

    def publish_states():
        for name, pub in pubs.items():
            msg = ActuatorState(name=name, joint_angle=hip_angle[0] if name == 'hip' else 1.0)
            msg.header.stamp = node.get_clock().now().to_msg()
            pub.publish(msg)

    peer.create_timer(0.002, publish_states)
    torques.clear()
    assert _spin_until(ex, lambda: len(torques) > 200)
    hip = [m.torque[0] for m in torques[-150:]]
    assert max(hip) > 0.5 and min(hip) < -0.5  # the multisine, both signs [N m]
    assert max(abs(t) for t in hip) <= 20.0  # its amplitude (the default)
    hip_angle[0] = 2.0  # far beyond the range: outward torque is cut
    torques.clear()
    assert _spin_until(ex, lambda: len(torques) > 200)
    assert (
        max(m.torque[0] for m in torques[-150:])
        <= 0.0
        < max(abs(m.torque[1]) for m in torques[-150:])
    )
    assert _spin_until(ex, lambda: any(
        kv.key == 'cut: hip: joint range' for d in diags for s in d.status for kv in s.values
    ), timeout=5.0)  # fmt: skip
    estop.publish(Bool(data=True))
    assert _spin_until(ex, lambda: bool(node.excitation.stopped))
    torques.clear()
    assert _spin_until(ex, lambda: len(torques) > 50)
    assert all(list(m.torque) == [0.0, 0.0] for m in torques[-40:])  # (older ones in flight)
    node.destroy_node()
    peer.destroy_node()
