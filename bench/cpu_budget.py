"""CPU the 1 kHz loop needs per control period: the reference and the fast path, side by side.

    python bench/cpu_budget.py [--seconds 4] [--estimator-rate 500] [--json]

The hardware graph's per-period work runs here in one Python thread, without DDS or executors,
twice on the same inputs in the same periods: the reference implementations (filterpy EKF,
numpy/Pinocchio state estimator and controller, rclpy serialization at every hop) and the fast
path the nodes run (compiled EKF and tracker, `backend: compiled` estimator and controller,
messages handed between co-located nodes without serialization). Per 1 ms period, thread CPU
time (CLOCK_THREAD_CPUTIME_ID: not inflated when other processes preempt this one) of

- hyposea_estimator: two HypoSEA EKF steps and R_m tracker updates (a simulated hopping record
  of each actuator);
- robot_state_estimator: its core on jimi_sim's sensor streams (Vicon poses at 500 Hz, joint
  samples at 1 kHz, the state estimated at `--estimator-rate`, as the node publishes it);
- centroidal_controller: `CentroidalController.step` on each estimate, as the composed
  real-time graph steps it (`trigger:=state`, so at `--estimator-rate`; its torque is held
  between them; it hops: ideal plant);
- hyposea_torque_controller: two torque-loop steps;
- messages: every message of one period filled and read back field by field (the conversion
  each hop costs, 2 ActuatorState, 2 HypoSeaEstimate, JointState, RobotState at the estimator
  rate, JointTorqueCommand, 2 ActuatorCommand, 1.5 PoseStamped); the reference also serializes
  and deserializes each (the transport floor between processes, without DDS itself);
- recording: each of those messages serialized once for the recorder (the container's
  telemetry tap): rclpy's serialize_message in the reference, the compiled serializer of
  jimi_common.cdr on the fast path;
- simulator: jimi_sim's step and sensors (absent on hardware; reported apart).

The plant is driven by the reference controller; the fast chain sees the same sensor data
(its outputs equal the reference's to 1e-9, jimi_*/test/*compiled*, *fast_path*).
"""

from __future__ import annotations

import argparse
import math
import time
from typing import Any

from common import emit, machine
import numpy as np
import pinocchio as pin
from rclpy.serialization import deserialize_message, serialize_message

from jimi_common import cdr
from jimi_control.controller import CentroidalController, EstimatedState, Safety
from jimi_control.gains import offline_gains
from jimi_control.hyposea_torque import ActuatorMeasurement, HypoSeaTorqueController
from jimi_description.params import load_robot
from jimi_estimator.filters import FilterConfig, HypoSeaFilter, Measurement
from jimi_estimator.hyposea_ekf import CompiledHypoSeaEkf
from jimi_estimator.online_id import CompiledElectricalTracker, ElectricalTracker
from jimi_estimator.robot_state import RobotStateEstimator, StateConfig, pose_from_quaternion
from jimi_estimator.simulate import simulate
from jimi_sim.physics import SensorConfig
from jimi_sim.physics.sensors import SensorSuite
from jimi_sim.sim_plant import JimiSimPlant

PERIOD = 1e-3  # control period [s]
WARMUP = 100  # periods not counted [-]
NODES = (
    'hyposea_estimator',
    'robot_state_estimator',
    'centroidal_controller',
    'hyposea_torque_controller',
    'messages',
    'recording',
)
IMPLEMENTATIONS = ('reference', 'fast')
NAMES = ('hip', 'knee')


def _traffic(estimator_rate: float) -> list[tuple[Any, float]]:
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
    estimate = HypoSeaEstimate(parameter_names=['R_m', 'L_m'], parameters=[2.6, 2.7e-3])
    return [
        (ActuatorState(), 2.0),
        (estimate, 2.0),
        (joints, 1.0),
        (RobotState(), estimator_rate * PERIOD),
        (JointTorqueCommand(name=['hip', 'knee'], torque=[0.0, 0.0]), 1.0),
        (ActuatorCommand(), 2.0),
        (PoseStamped(), 1.5),  # 3 bodies at 500 Hz
    ]


def _flat_fields(msg: Any) -> list[tuple[Any, str]]:
    """(owner, field) of every leaf field of a message, nested ones included."""
    out = []
    for name in msg.get_fields_and_field_types():
        value = getattr(msg, name)
        if hasattr(value, 'get_fields_and_field_types'):
            out.extend(_flat_fields(value))
        else:
            out.append((msg, name))
    return out


def _convert(fields: list[tuple[Any, str]]) -> None:
    """Fill every field and read it back: the conversion work of one hop."""
    for owner, name in fields:
        setattr(owner, name, getattr(owner, name))


class _Chain:
    """One implementation of the 1 kHz chain (estimators, controllers)."""

    def __init__(self, fast: bool, robot: Any, records: dict[str, Any], rate: float):
        backend = 'compiled' if fast else 'pinocchio'
        self.fast = fast
        self.records = records
        config = FilterConfig(kind='ekf')
        self.filters: dict[str, Any] = {
            n: (CompiledHypoSeaEkf if fast else HypoSeaFilter)(robot.actuators[n], config)
            for n in NAMES
        }
        tracker = CompiledElectricalTracker if fast else ElectricalTracker
        self.trackers = {
            n: tracker(robot.actuators[n].R_m, robot.actuators[n].K_T, robot.actuators[n].L_m)
            for n in NAMES
        }
        self.state_estimator = RobotStateEstimator(
            robot, StateConfig(joint_accel_std=10.0, backend=backend)
        )
        self.controller = CentroidalController(robot, offline_gains(), backend=backend)
        self.controller.arm(True)
        self.torque = {n: HypoSeaTorqueController(robot.actuators[n]) for n in NAMES}
        self.estimate_every = max(1, round(1.0 / (rate * PERIOD)))
        self.state: EstimatedState | None = None
        self.held: tuple[np.ndarray, Any] | None = None  # the last step's (torque, status)
        self.cpu = dict.fromkeys(NODES, 0)  # [ns]

    def hyposea(self, k: int) -> None:
        for n in NAMES:
            r = self.records[n]
            args = (r.stamp[k], r.meas_current[k], r.meas_theta_r[k], r.meas_theta_e[k])
            v = r.meas_voltage[k]
            if self.fast:
                out = self.filters[n].step_values(*args, v)
                i_m, w_r = out[20], out[21]  # hyposea_ekf.O_PSI: i_m, thetadot_r
            else:
                est = self.filters[n].step(Measurement(*args, v))
                i_m, w_r = est.psi[0], est.psi[1]
            self.trackers[n].update(r.stamp[k], v, i_m, w_r)

    def robot_state(self, k: int, t: float, poses: list[Any], joints: tuple[Any, ...]) -> None:
        est = self.state_estimator
        for pose in poses:
            est.add_pose(pose_from_quaternion(*pose))
        est.add_joints(*joints)
        if k % self.estimate_every == 0:
            e = est.estimate(t)
            if e is not None:
                self.state = EstimatedState(stamp=t, q=e.q, v=e.v, contact=e.contact, grf=e.grf)

    def control(self, k: int, t: float, truth: EstimatedState) -> tuple[np.ndarray, Any]:
        """A step at each new estimate (trigger:=state); the held torque in between."""
        if self.held is None or k % self.estimate_every == 0:
            self.held = self.controller.step(t, self.state if self.state is not None else truth)
        return self.held

    def torque_loops(self, k: int, t: float, tau: np.ndarray) -> None:
        for j, n in enumerate(NAMES):
            r = self.records[n]
            meas = ActuatorMeasurement(
                stamp=t,
                joint_angle=float(r.theta_j[k]),
                spring_deflection=float(r.meas_theta_e[k]),
                rotor_velocity=math.nan,
                rotor_angle=float(r.meas_theta_r[k]),
                motor_current=float(r.meas_current[k]),
                bus_voltage=float(r.meas_bus_voltage[k]),
            )
            self.torque[n].step(t, float(tau[j]), meas, t)


def _reps(per: float, k: int) -> int:
    """How many of a message period k carries: 1.5 per period is 2, 1, 2, ..."""
    return int(per) + (per % 1.0 > 0.0 and k % 2 == 0)


def run(seconds: float, estimator_rate: float) -> dict[str, object]:
    """Both chains for `seconds` of simulated time; CPU per period of each part."""
    robot = load_robot('design')
    plant = JimiSimPlant(robot)
    sensors = SensorSuite(plant.sim, SensorConfig(enabled=True), seed=1)
    sensors.reset()
    steps = round(seconds / PERIOD)
    records = {
        n: simulate(robot.actuators[n], seconds + 0.1, 'hopping', seed=k + 2)
        for k, n in enumerate(NAMES)
    }
    chains = {
        impl: _Chain(impl == 'fast', robot, records, estimator_rate) for impl in IMPLEMENTATIONS
    }
    traffic = [
        (type(m), serialize_message(m), m, _flat_fields(m), per)
        for m, per in _traffic(estimator_rate)
    ]
    sim_ns = 0
    clock = time.thread_time_ns
    fallen: str | bool = False
    hops = 0
    for k in range(steps):
        t = plant.sim.t
        t0 = clock()
        readings = sensors.vicon()
        hip, knee = plant.sim.actuator_truth('hip'), plant.sim.actuator_truth('knee')
        sim_ns += clock() - t0
        poses = [
            (r.body, r.capture_time, r.position, pin.Quaternion(r.rotation).coeffs())
            for r in readings
            if not r.occluded
        ]
        joints = (
            t,
            hip.joint_angle,
            knee.joint_angle,
            np.array([hip.joint_velocity, knee.joint_velocity]),
            np.array([hip.joint_torque, knee.joint_torque]),
        )
        truth = plant.state()
        tau_ref = np.zeros(2)
        for impl, chain in chains.items():
            c = chain.cpu
            t1 = clock()
            chain.hyposea(k)
            t2 = clock()
            chain.robot_state(k, t, poses, joints)
            t3 = clock()
            tau, status = chain.control(k, t, truth)
            t4 = clock()
            chain.torque_loops(k, t, tau)
            t5 = clock()
            for msg_type, raw, msg, fields, per in traffic:
                for _ in range(_reps(per, k)):
                    _convert(fields)
                    if impl == 'reference':
                        serialize_message(msg)
                        deserialize_message(raw, msg_type)
            t6 = clock()
            for msg_type, _, msg, _, per in traffic:
                record = serialize_message if impl == 'reference' else cdr.serializer(msg_type)
                for _ in range(_reps(per, k)):
                    record(msg)
            t7 = clock()
            if k >= WARMUP:  # the first calls load (or compile) the numba caches
                for name, ns in zip(
                    NODES, (t2 - t1, t3 - t2, t4 - t3, t5 - t4, t6 - t5, t7 - t6), strict=True
                ):
                    c[name] += ns
            if impl == 'reference':
                tau_ref, hops = tau, status.hop_count
                if status.safety_state != Safety.ARMED:
                    fallen = status.safety_reason
        if fallen:
            break
        t8 = clock()
        plant.apply(tau_ref, PERIOD)
        sim_ns += clock() - t8
    periods = k + 1 - WARMUP
    table = {
        impl: {n: round(chain.cpu[n] * 1e-3 / periods, 1) for n in NODES}
        for impl, chain in chains.items()
    }
    totals = {impl: round(sum(v.values()), 1) for impl, v in table.items()}
    return {
        'periods': periods,
        'hops': hops,
        'fallen': fallen,
        'estimator_rate_hz': estimator_rate,
        # node-to-node messages per period (composed: intra-process hand-overs, no DDS)
        'messages_per_period': round(sum(per for *_, per in traffic), 2),
        'cpu_us_per_period': table,
        'total_us_per_period': totals,
        'fast_over_reference': round(totals['fast'] / totals['reference'], 3),
        'cores_needed_at_1khz': {impl: round(v * 1e-6 / PERIOD, 3) for impl, v in totals.items()},
        'simulator_us_per_period': round(sim_ns * 1e-3 / periods, 1),
        'machine': machine(),
    }


def main() -> None:
    """Command line."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seconds', type=float, default=4.0, help='simulated time [s]')
    parser.add_argument(
        '--estimator-rate', type=float, default=500.0, help='robot_state rate [Hz] (node: rate)'
    )
    parser.add_argument('--json', action='store_true', help='one JSON object')
    args = parser.parse_args()
    emit('cpu_budget', run(args.seconds, args.estimator_rate), args.json)


if __name__ == '__main__':
    main()
