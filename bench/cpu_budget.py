"""CPU the 1 kHz loop needs per control period, component by component, in one process.

    python bench/cpu_budget.py [--seconds 4] [--json]

The whole loop of the hardware graph runs here in one Python thread, without DDS or executors,
so the figures are a lower bound on what the separate nodes spend: per 1 ms period, thread CPU
time (CLOCK_THREAD_CPUTIME_ID: not inflated when other processes preempt this one) of

- hyposea_estimator: two HypoSEA EKF steps (a simulated hopping record of each actuator);
- robot_state_estimator: its core on jimi_sim's sensor streams (Vicon poses, joint samples);
- centroidal_controller: `CentroidalController.step` on that estimate (it hops: ideal plant);
- hyposea_torque_controller: two torque-loop steps;
- messages: rclpy serialize + deserialize of every message one period sends between the nodes
  (2 ActuatorState, 2 HypoSeaEstimate, JointState, RobotState, JointTorqueCommand,
  2 ActuatorCommand, 1.5 PoseStamped): the floor of the transport, without DDS itself;
- simulator: jimi_sim's step and sensors (absent on hardware; reported apart).

Their sum, without the simulator, is the core-seconds per second the loop needs at 1 kHz before
any middleware: compare it with the machine's cores (issue 8's real-time targets).
"""

from __future__ import annotations

import argparse
import math
import time

from common import emit, machine
import numpy as np
import pinocchio as pin
from rclpy.serialization import deserialize_message, serialize_message

from jimi_control.controller import CentroidalController, EstimatedState, Safety
from jimi_control.hyposea_torque import ActuatorMeasurement, HypoSeaTorqueController
from jimi_control.scenarios import _offline_gains
from jimi_control.sim_plant import JimiSimPlant
from jimi_description.params import load_robot
from jimi_estimator.filters import FilterConfig, HypoSeaFilter, Measurement
from jimi_estimator.robot_state import RobotStateEstimator, pose_from_quaternion
from jimi_estimator.simulate import simulate
from jimi_sim.physics import SensorConfig
from jimi_sim.physics.sensors import SensorSuite

PERIOD = 1e-3  # control period [s]
COMPONENTS = (
    'hyposea_estimator',
    'robot_state_estimator',
    'centroidal_controller',
    'hyposea_torque_controller',
    'messages',
    'simulator',
)


def _messages() -> list[tuple[object, float]]:
    """(message, how many per period) of one period's traffic between the nodes."""
    from geometry_msgs.msg import PoseStamped
    from sensor_msgs.msg import JointState

    from jimi_msgs.msg import (  # type: ignore[attr-defined]
        ActuatorCommand,
        ActuatorState,
        HypoSeaEstimate,
        JointTorqueCommand,
        RobotState,
    )

    joints = JointState(name=['hip', 'knee'], position=[0.1, -1.0], velocity=[0.0, 0.0])
    joints.effort = [0.0, 0.0]
    return [
        (ActuatorState(), 2.0),
        (HypoSeaEstimate(), 2.0),
        (joints, 1.0),
        (RobotState(), 1.0),
        (JointTorqueCommand(), 1.0),
        (ActuatorCommand(), 2.0),
        (PoseStamped(), 1.5),  # 3 bodies at 500 Hz
    ]


def run(seconds: float) -> dict[str, object]:
    """Run the loop for `seconds` of simulated time; CPU per period of each component."""
    robot = load_robot('design')
    plant = JimiSimPlant(robot)
    sensors = SensorSuite(plant.sim, SensorConfig(enabled=True), seed=1)
    sensors.reset()
    estimator = RobotStateEstimator(robot)
    controller = CentroidalController(robot, _offline_gains('jimi_sim'))
    controller.arm(True)
    steps = round(seconds / PERIOD)
    names = ('hip', 'knee')
    records = {
        n: simulate(robot.actuators[n], seconds + 0.1, 'hopping', seed=k + 2)
        for k, n in enumerate(names)
    }
    filters = {n: HypoSeaFilter(robot.actuators[n], FilterConfig(kind='ekf')) for n in names}
    torque = {n: HypoSeaTorqueController(robot.actuators[n]) for n in names}
    traffic = [(type(m), serialize_message(m), m, per) for m, per in _messages()]
    cpu = dict.fromkeys(COMPONENTS, 0)  # [ns]
    clock = time.thread_time_ns
    hops = 0
    fallen = ''
    for k in range(steps):
        t = plant.sim.t
        t0 = clock()
        readings = sensors.vicon()
        t1 = clock()
        for n in names:
            r = records[n]
            filters[n].step(
                Measurement(
                    r.stamp[k], r.meas_current[k], r.meas_theta_r[k], r.meas_theta_e[k],
                    r.meas_voltage[k],
                )
            )  # fmt: skip
        t2 = clock()
        for reading in readings:
            if not reading.occluded:
                quat = pin.Quaternion(reading.rotation).coeffs()
                pose = pose_from_quaternion(
                    reading.body, reading.capture_time, reading.position, quat
                )
                estimator.add_pose(pose)
        hip, knee = plant.sim.actuator_truth('hip'), plant.sim.actuator_truth('knee')
        estimator.add_joints(
            t,
            hip.joint_angle,
            knee.joint_angle,
            np.array([hip.joint_velocity, knee.joint_velocity]),
            np.array([hip.joint_torque, knee.joint_torque]),
        )
        est = estimator.estimate(t)
        t3 = clock()
        if est is None:
            state = plant.state()
        else:
            state = EstimatedState(stamp=t, q=est.q, v=est.v, contact=est.contact, grf=est.grf)
        tau, status = controller.step(t, state)
        t4 = clock()
        for j, n in enumerate(names):
            r = records[n]
            meas = ActuatorMeasurement(
                stamp=t,
                joint_angle=float(r.theta_j[k]),
                spring_deflection=float(r.meas_theta_e[k]),
                rotor_velocity=math.nan,
                rotor_angle=float(r.meas_theta_r[k]),
                motor_current=float(r.meas_current[k]),
                bus_voltage=float(r.meas_bus_voltage[k]),
            )
            torque[n].step(t, float(tau[j]), meas, t)
        t5 = clock()
        for msg_type, raw, msg, per in traffic:
            reps = int(per) + (per % 1.0 > 0.0 and k % 2 == 0)  # 1.5 per period: 2, 1, 2, 1
            for _ in range(reps):
                serialize_message(msg)
                deserialize_message(raw, msg_type)
        t6 = clock()
        hops = status.hop_count
        if status.safety_state != Safety.ARMED:
            fallen = status.safety_reason
            break
        plant.apply(tau, PERIOD)
        t7 = clock()
        for name, ns in zip(
            COMPONENTS,
            (t2 - t1, t3 - t2, t4 - t3, t5 - t4, t6 - t5, (t1 - t0) + (t7 - t6)),
            strict=True,
        ):
            cpu[name] += ns
    periods = k + 1
    per_period_us = {name: cpu[name] * 1e-3 / periods for name in COMPONENTS}
    loop_us = sum(v for name, v in per_period_us.items() if name != 'simulator')
    return {
        'periods': periods,
        'hops': hops,
        'fallen': fallen or False,
        'cpu_us_per_period': {k: round(v, 1) for k, v in per_period_us.items()},
        'loop_without_simulator_us': round(loop_us, 1),
        'cores_needed_at_1khz': round(loop_us * 1e-6 / PERIOD, 3),
        'cores_needed_with_simulator': round(
            (loop_us + per_period_us['simulator']) * 1e-6 / PERIOD, 3
        ),
        'machine': machine(),
    }


def main() -> None:
    """Command line."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seconds', type=float, default=4.0, help='simulated time [s]')
    parser.add_argument('--json', action='store_true', help='one JSON object')
    args = parser.parse_args()
    emit('cpu_budget', run(args.seconds), args.json)


if __name__ == '__main__':
    main()
