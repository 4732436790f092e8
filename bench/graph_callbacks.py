"""CPU of the composed robot graph's own callbacks per 1 ms period: the real nodes, one thread.

    python bench/graph_callbacks.py [--seconds 3] [--profile] [--json]

The estimators and controllers run as the container runs them (jimi_robot: one process, the
intra-process bus, the controller stepped at each robot_state), fed by stand-ins for the
driver and the Vicon bridge that publish what those publish (2 ActuatorState and a JointState
per period, 3 PoseStamped every 2 ms) from jimi_sim's HypoSEA plant and sensor models; every
callback, message fill and conversion is the node code's. What is not here: UDP, the driver's
and the bridge's decoding, the executor. Thread CPU time per period of:

- hip, knee: publishing that actuator's state (its EKF + tracker, its torque loop);
- joints: publishing joint_states (robot_state_estimator, and at its rate the controller);
- vicon: publishing the poses (robot_state_estimator's pose fusion).

`--profile` prints the top functions (cProfile) instead.
"""

from __future__ import annotations

import argparse
import cProfile
import math
import pstats
import time
from typing import Any

from common import emit, machine
from geometry_msgs.msg import PoseStamped
import numpy as np
import pinocchio as pin
import rclpy
from rclpy.context import Context
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data
from rclpy.time import Time
from sensor_msgs.msg import JointState

from jimi_common import intra_process as ipc
from jimi_control.centroidal_controller_node import CentroidalControllerNode
from jimi_control.gains import SEA_GAINS
from jimi_control.hyposea_torque_controller_node import HypoSeaTorqueControllerNode
from jimi_description.params import load_robot
from jimi_estimator.conversions import seconds_to_stamp
from jimi_estimator.hyposea_estimator_node import HypoSeaEstimatorNode
from jimi_estimator.robot_state_estimator_node import RobotStateEstimatorNode
from jimi_msgs.msg import ActuatorCommand, ActuatorState, JointTorqueCommand  # type: ignore
from jimi_sim.physics import SensorConfig
from jimi_sim.physics.sensors import SensorSuite
from jimi_sim.sim_plant import JimiSimPlant

PERIOD = 1e-3  # [s]
WARMUP = 200  # periods not counted (numba caches, the first stance)
PARTS = ('hip', 'knee', 'joints', 'vicon')


def _stamp(msg: Any, t: float) -> None:
    seconds_to_stamp(t, msg.header.stamp)


class _Graph:
    """The composed nodes plus the driver and bridge stand-ins, on one context with a bus."""

    def __init__(self, context: Context, robot_name: str):
        ipc.install(context)
        sim_time = [Parameter('use_sim_time', Parameter.Type.BOOL, True)]
        robot = [Parameter('robot', Parameter.Type.STRING, robot_name)]
        gains = [Parameter(k, Parameter.Type.DOUBLE, float(v)) for k, v in SEA_GAINS.items()]
        control = [
            *gains,
            Parameter('trigger', Parameter.Type.STRING, 'state'),
            Parameter('rate', Parameter.Type.DOUBLE, 500.0),
            Parameter('qp_time_limit', Parameter.Type.DOUBLE, 0.1),
        ]
        kw = {'context': context}
        self.nodes = [
            HypoSeaEstimatorNode(parameter_overrides=sim_time + robot, **kw),
            RobotStateEstimatorNode(parameter_overrides=sim_time + robot, **kw),
            CentroidalControllerNode(parameter_overrides=sim_time + robot + control, **kw),
            HypoSeaTorqueControllerNode(parameter_overrides=sim_time + robot, **kw),
        ]
        self.stub = rclpy.create_node('driver_and_bridge', context=context)
        sensor = qos_profile_sensor_data
        self.state_pubs = {
            n: ipc.create_publisher(self.stub, ActuatorState, f'actuators/{n}/state', sensor)
            for n in ('hip', 'knee')
        }
        self.joint_pub = ipc.create_publisher(self.stub, JointState, 'joint_states', sensor)
        self.pose_pubs = {
            b: ipc.create_publisher(self.stub, PoseStamped, f'vicon/{b}/pose', sensor)
            for b in ('body', 'thigh', 'shank')
        }
        self.torque = np.zeros(2)
        self.commands = 0
        ipc.create_subscription(
            self.stub, JointTorqueCommand, 'joint_torque_command', self._on_torque, sensor
        )
        for n in ('hip', 'knee'):
            ipc.create_subscription(
                self.stub, ActuatorCommand, f'actuators/{n}/command', self._on_command, sensor
            )
        ipc.finalize(context)
        self.clocks = [n.get_clock() for n in self.nodes]
        self.controller = self.nodes[2]
        self.controller.core.arm(True)
        self.states = {n: ActuatorState(name=n) for n in ('hip', 'knee')}
        self.joints = JointState(name=['hip', 'knee'])

    def _on_torque(self, msg: JointTorqueCommand) -> None:
        self.torque = np.array(msg.torque, dtype=float)

    def _on_command(self, msg: ActuatorCommand) -> None:
        self.commands += 1

    def set_time(self, t: float) -> None:
        now = Time(nanoseconds=round(t * 1e9))
        for clock in self.clocks:
            clock.set_ros_time_override(now)

    def destroy(self) -> None:
        for node in [*self.nodes, self.stub]:
            node.destroy_node()


def run(seconds: float, profile: bool, robot_name: str = 'design') -> dict[str, Any]:
    """The graph for `seconds` of simulated time; CPU per period of each part."""
    context = Context()
    rclpy.init(context=context)
    robot = load_robot(robot_name)
    plant = JimiSimPlant(robot, actuators='hyposea')
    sensors = SensorSuite(plant.sim, SensorConfig(enabled=True), seed=1)
    sensors.reset()
    graph = _Graph(context, robot_name)
    cpu = dict.fromkeys(PARTS, 0)
    clock = time.thread_time_ns
    profiler = cProfile.Profile() if profile else None
    steps = round(seconds / PERIOD)
    try:
        for k in range(steps):
            t = plant.t
            graph.set_time(t)
            readings = {n: sensors.status(n) for n in ('hip', 'knee')}
            poses = [r for r in sensors.vicon() if not r.occluded]
            if k == WARMUP and profiler is not None:
                profiler.enable()
            marks = [clock()]
            for name in ('hip', 'knee'):
                r = readings[name]
                msg = graph.states[name]
                if r is not None:
                    _stamp(msg, r.stamp)
                    msg.sequence = r.sequence
                    msg.rotor_angle, msg.rotor_velocity = r.rotor_angle, math.nan
                    msg.spring_deflection, msg.joint_angle = r.spring_deflection, r.joint_angle
                    msg.spring_torque, msg.motor_current = r.spring_torque, r.motor_current
                    msg.bus_voltage, msg.applied_duty = r.bus_voltage, r.applied_duty
                    msg.applied_voltage = r.applied_voltage
                    graph.state_pubs[name].publish(msg)
                marks.append(clock())
            hip, knee = readings['hip'], readings['knee']
            if hip is not None and knee is not None:
                js = graph.joints
                _stamp(js, t)
                js.position = [hip.joint_angle, knee.joint_angle]
                js.velocity = [hip.joint_velocity, knee.joint_velocity]
                js.effort = [hip.joint_torque, knee.joint_torque]
                graph.joint_pub.publish(js)
            marks.append(clock())
            for r in poses:
                pose = PoseStamped()
                _stamp(pose, r.capture_time)
                pose.header.frame_id = 'world'
                p, q = pose.pose.position, pose.pose.orientation
                p.x, p.y, p.z = (float(v) for v in r.position)
                q.x, q.y, q.z, q.w = (float(v) for v in pin.Quaternion(r.rotation).coeffs())
                graph.pose_pubs[r.body].publish(pose)
            marks.append(clock())
            if k >= WARMUP:
                for part, a, b in zip(PARTS, marks[:-1], marks[1:], strict=True):
                    cpu[part] += b - a
            plant.apply(graph.torque, PERIOD)
        if profiler is not None:
            profiler.disable()
            pstats.Stats(profiler).sort_stats('tottime').print_stats(35)
        periods = steps - WARMUP
        status = graph.controller.core.status
        per_period = {p: round(cpu[p] * 1e-3 / periods, 1) for p in PARTS}
        return {
            'periods': periods,
            'hops': status.hop_count,
            'safety': status.safety_reason or 'armed',
            'commands_per_period': round(graph.commands / steps, 2),
            'cpu_us_per_period': per_period,
            'total_us_per_period': round(sum(per_period.values()), 1),
            'machine': machine(),
        }
    finally:
        graph.destroy()
        rclpy.shutdown(context=context)


def main() -> None:
    """Command line."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seconds', type=float, default=3.0, help='simulated time [s]')
    parser.add_argument('--profile', action='store_true', help='print a cProfile table')
    parser.add_argument('--json', action='store_true', help='one JSON object')
    args = parser.parse_args()
    emit('graph_callbacks', run(args.seconds, args.profile), args.json)


if __name__ == '__main__':
    main()
