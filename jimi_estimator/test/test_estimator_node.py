"""hyposea_estimator in a private ROS context: estimates, diagnostics, bad data counted."""

import math
import time

from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data

from jimi_description.params import load_robot
from jimi_estimator.conversions import seconds_to_stamp
from jimi_estimator.errors import EstimatorParameterError
from jimi_estimator.hyposea_estimator_node import HypoSeaEstimatorNode
from jimi_estimator.simulate import simulate
from jimi_msgs.msg import ActuatorState, HypoSeaEstimate  # type: ignore[attr-defined]

P = load_robot('as_built').actuators['knee']


@pytest.fixture
def context(ros_domain_id):
    ctx = Context()
    rclpy.init(context=ctx, domain_id=ros_domain_id)
    yield ctx
    rclpy.try_shutdown(context=ctx)


def _spin_until(executor, cond, timeout=20.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end and not cond():
        executor.spin_once(timeout_sec=0.01)
    return cond()


def test_node_publishes_estimates_and_counts_bad_samples(context):
    node = HypoSeaEstimatorNode(
        context=context, parameter_overrides=[Parameter('actuators', value=['knee'])]
    )
    peer = rclpy.create_node('peer', context=context)
    ex = SingleThreadedExecutor(context=context)
    ex.add_node(node)
    ex.add_node(peer)
    estimates, diags = [], []
    peer.create_subscription(
        HypoSeaEstimate, 'actuators/knee/estimate', estimates.append, qos_profile_sensor_data
    )
    peer.create_subscription(DiagnosticArray, 'diagnostics', diags.append, 10)
    pub = peer.create_publisher(ActuatorState, 'actuators/knee/state', qos_profile_sensor_data)
    assert _spin_until(ex, lambda: pub.get_subscription_count() > 0)
    r = simulate(P, 0.4, 'hopping', seed=1)
    sent = 0
    for k in range(r.t.size):
        msg = ActuatorState()
        seconds_to_stamp(10.0 + r.stamp[k], msg.header.stamp)
        msg.name = 'knee'
        msg.rotor_angle = float(r.meas_theta_r[k])
        msg.rotor_velocity = math.nan
        msg.spring_deflection = float(r.meas_theta_e[k])
        msg.motor_current = math.nan if k % 40 == 39 else float(r.meas_current[k])
        msg.applied_voltage = float(r.meas_voltage[k])
        pub.publish(msg)
        sent += 1
        for _ in range(4):  # sensor-data QoS keeps 5 samples: keep the queues short
            ex.spin_once(timeout_sec=0.001)
    # best effort on a loaded machine: many, not all, samples arrive
    assert _spin_until(ex, lambda: len(estimates) >= min(50, sent) and diags)
    last = estimates[-1]
    assert last.name == 'knee' and last.filter == HypoSeaEstimate.FILTER_EKF
    assert np.isfinite(last.joint_torque) and np.isfinite(last.power_unmodelled)
    assert 'R_m' in last.parameter_names
    assert _spin_until(
        ex,
        lambda: any(
            kv.key == 'rejected_nonfinite' and int(kv.value) >= 1
            for d in diags
            for s in d.status
            for kv in s.values
        ),
    )
    node.destroy_node()
    peer.destroy_node()


def test_unknown_actuator_is_refused_by_name(context):
    with pytest.raises(EstimatorParameterError, match="'elbow' not in as_built"):
        HypoSeaEstimatorNode(
            context=context, parameter_overrides=[Parameter('actuators', value=['elbow'])]
        )


def test_robot_state_node_builds_state_from_vicon_and_joint_states(context):
    from geometry_msgs.msg import PoseStamped
    import pinocchio as pin
    from sensor_msgs.msg import JointState

    from jimi_description.model import build_model
    from jimi_estimator.robot_state_estimator_node import RobotStateEstimatorNode
    from jimi_msgs.msg import RobotState  # type: ignore[attr-defined]

    robot = load_robot('as_built')
    jm = build_model(robot)
    q = np.array([0.2, 0.9, 0.05, -0.4, 0.8])
    data = jm.model.createData()
    pin.framesForwardKinematics(jm.model, data, q)
    M = data.oMf[jm.model.getFrameId('body_com')]
    node = RobotStateEstimatorNode(context=context)
    peer = rclpy.create_node('peer2', context=context)
    ex = SingleThreadedExecutor(context=context)
    ex.add_node(node)
    ex.add_node(peer)
    states = []
    peer.create_subscription(RobotState, 'robot_state', states.append, qos_profile_sensor_data)
    js_pub = peer.create_publisher(JointState, 'joint_states', qos_profile_sensor_data)
    pose_pub = peer.create_publisher(PoseStamped, 'vicon/body/pose', qos_profile_sensor_data)

    def publish():
        now = node.get_clock().now().to_msg()
        js = JointState(name=['hip', 'knee'], position=[q[3], q[4]], velocity=[0.0, 0.0])
        js.header.stamp = now
        js_pub.publish(js)
        pose = PoseStamped()
        pose.header.stamp = now
        pose.header.frame_id = 'world'
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = M.translation
        qx, qy, qz, qw = pin.Quaternion(M.rotation).coeffs()
        pose.pose.orientation.x, pose.pose.orientation.y = qx, qy
        pose.pose.orientation.z, pose.pose.orientation.w = qz, qw
        pose_pub.publish(pose)

    peer.create_timer(0.002, publish)
    # held still in the air: the momentum model starts from a free fall and learns the holding
    # force (external_force_std) within about 0.5 s
    assert _spin_until(ex, lambda: len(states) > 20 and abs(states[-1].p_cz) < 0.05)
    s = states[-1]
    assert s.source_body == 'body'
    assert s.hip_angle == pytest.approx(q[3]) and s.knee_angle == pytest.approx(q[4])
    assert s.theta_body == pytest.approx(q[2], abs=1e-4)
    assert s.total_mass == pytest.approx(robot.total_mass)
    assert abs(s.p_cx) < 0.05 and abs(s.p_cz) < 0.05  # standing still
    node.destroy_node()
    peer.destroy_node()


def test_shipped_node_yaml_matches_the_declared_defaults(context):
    import yaml

    from jimi_estimator.robot_state_estimator_node import RobotStateEstimatorNode

    config = __import__('pathlib').Path(__file__).resolve().parents[1] / 'config'
    for node_cls, name in (
        (HypoSeaEstimatorNode, 'hyposea_estimator'),
        (RobotStateEstimatorNode, 'robot_state_estimator'),
    ):
        shipped = yaml.safe_load((config / f'{name}.yaml').read_text())[name]['ros__parameters']
        node = node_cls(context=context)
        for key, value in shipped.items():
            assert node.get_parameter(key).value == value, (name, key)
            assert node.describe_parameter(key).read_only
        node.destroy_node()


def test_robot_state_node_from_actuator_states_publishes_joint_states(context):
    from sensor_msgs.msg import JointState

    from jimi_estimator.robot_state_estimator_node import RobotStateEstimatorNode

    node = RobotStateEstimatorNode(
        context=context, parameter_overrides=[Parameter('joint_source', value='actuators')]
    )
    peer = rclpy.create_node('peer3', context=context)
    ex = SingleThreadedExecutor(context=context)
    ex.add_node(node)
    ex.add_node(peer)
    joints = []
    peer.create_subscription(JointState, 'joint_states', joints.append, qos_profile_sensor_data)
    pubs = {
        n: peer.create_publisher(ActuatorState, f'actuators/{n}/state', qos_profile_sensor_data)
        for n in ('hip', 'knee')
    }

    def publish():
        for n, angle in (('hip', -0.4), ('knee', 0.8)):
            msg = ActuatorState()
            msg.header.stamp = node.get_clock().now().to_msg()
            msg.name = n
            msg.joint_angle = angle
            pubs[n].publish(msg)

    peer.create_timer(0.002, publish)
    assert _spin_until(ex, lambda: len(joints) > 5)
    assert list(joints[-1].name) == ['hip', 'knee']
    assert list(joints[-1].position) == pytest.approx([-0.4, 0.8])
    with pytest.raises(EstimatorParameterError, match="joint_source = 'x'"):
        RobotStateEstimatorNode(
            context=context, parameter_overrides=[Parameter('joint_source', value='x')]
        )
    node.destroy_node()
    peer.destroy_node()
