"""Simulated identification experiments: records of the robot as its sensors would give them.

The robot is jimi_sim's (HypoSEAs with their winding, rotor, gears and nonlinear spring; the
rigid body; the harness), its true parameters drawn at random around the description; the
readings come from jimi_sim's sensor models (quantized encoders, current noise, stamp jitter,
Vicon noise at 500 Hz). Two experiments, as in the lab:
- `harness_record`: hung in the harness, sysid_exciter's multisine through the torque loops;
- `hopping_record`: hopping under the centroidal controller (given the true robot: the
  controller's model is not what is being tested here).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import replace
import math
from pathlib import Path

import numpy as np

from jimi_control.controller import CentroidalController
from jimi_control.excitation import Excitation, ExcitationSettings, JointSample
from jimi_control.gains import offline_gains
from jimi_control.hyposea_torque import MODE_DISABLED, ActuatorMeasurement, HypoSeaTorqueController
from jimi_description.hyposea import spring_torque
from jimi_description.params import ACTUATOR_NAMES, LinkParams, RobotParams
from jimi_estimator.bag_io import PlanarPose, StateSample, write_actuator_bag
from jimi_estimator.robot_record import (
    ActuatorSamples,
    BodyPoses,
    RobotRecord,
    base_from_poses,
)
from jimi_sim.physics import SimConfig, Simulator
from jimi_sim.physics.config import HarnessConfig, SensorConfig
from jimi_sim.physics.sensors import SensorSuite
from jimi_sim.sim_plant import JimiSimPlant

HYPOSEA_RANDOM = ('R_m', 'L_m', 'K_T', 'I_r', 'b_r', 'b_e', 'b_j', 'K_e', 'l_p')


def random_truth(
    prior: RobotParams, rng: np.random.Generator, actuator: float = 0.3, mass: float = 0.15
) -> RobotParams:
    """HypoSEA values within +-`actuator`, link masses and inertias within +-`mass` of prior."""
    acts = {
        name: replace(
            p,
            **{
                k: getattr(p, k) * (1.0 + rng.uniform(-actuator, actuator)) for k in HYPOSEA_RANDOM
            },
        )
        for name, p in prior.actuators.items()
    }
    links = {}
    for name in ('body', 'thigh', 'shank'):
        link: LinkParams = getattr(prior, name)
        links[name] = replace(
            link,
            mass=link.mass * (1.0 + rng.uniform(-mass, mass)),
            inertia=link.inertia * (1.0 + rng.uniform(-mass, mass)),
        )
    return replace(
        prior, actuators=acts, body=links['body'], thigh=links['thigh'], shank=links['shank']
    )


# [N m] hip, knee, as overrides/harness_excitation.yaml: the hip's spring must deflect past
# ~0.4 rad for its cubic term (K_e apart from K_e l_p) to reach a few % of the spring torque
HARNESS_AMPLITUDE = (35.0, 20.0)


class _Readings:
    """Collects board status and Vicon readings of a simulation."""

    def __init__(self, sim: Simulator, seed: int, sensors: SensorConfig | None = None) -> None:
        # stamps are the boards' sample times: the sensor model's stamp jitter (a host's
        # receipt stamp) is left out
        config = sensors or SensorConfig(enabled=True, status_jitter_std=0.0)
        self.sensors = SensorSuite(sim, config, seed=seed)
        self.sensors.reset()
        self.status: dict[str, list[tuple[float, ...]]] = {n: [] for n in ACTUATOR_NAMES}
        self.vicon: dict[str, list[tuple[float, ...]]] = {}
        self.latest: dict[str, ActuatorMeasurement] = {}

    def poll(self, sim: Simulator) -> None:
        """Take a status of each actuator (if its packet arrives) and the Vicon frames due."""
        for name in ACTUATOR_NAMES:
            r = self.sensors.status(name)
            if r is None:
                continue
            # as jimi_sim's boards report it: the voltage applied over the period before
            self.status[name].append(
                (r.stamp, r.rotor_angle, r.spring_deflection, r.motor_current, r.applied_voltage)
            )
            self.latest[name] = ActuatorMeasurement(
                sim.t, r.joint_angle, r.spring_deflection, r.rotor_velocity, r.rotor_angle,
                r.motor_current, r.bus_voltage,
            )  # fmt: skip
        for v in self.sensors.vicon():
            if v.occluded:
                continue
            R = v.rotation
            theta = math.atan2(-R[0, 2], R[2, 2])
            self.vicon.setdefault(v.body, []).append(
                (v.capture_time, v.position[0], v.position[2], theta)
            )

    def record(self, prior: RobotParams, source: str) -> RobotRecord:
        """The readings as the identification gets them (the prior's geometry for the base)."""
        acts = {}
        for name, rows in self.status.items():
            a = np.array(rows)
            a = a[np.argsort(a[:, 0])]
            acts[name] = ActuatorSamples(a[:, 0], a[:, 1], a[:, 2], a[:, 3], a[:, 4])
        poses = {}
        for body, rows in self.vicon.items():
            a = np.array(rows)
            poses[body] = BodyPoses(a[:, 0], a[:, 1], a[:, 2], np.unwrap(a[:, 3]))
        return RobotRecord(acts, base_from_poses(poses, acts, prior), source)


def harness_record(
    truth: RobotParams,
    prior: RobotParams,
    duration: float = 20.0,
    seed: int = 0,
    amplitude: tuple[float, float] = HARNESS_AMPLITUDE,
) -> RobotRecord:
    """Hung in the harness, each joint driven by sysid_exciter's guarded multisine.

    amplitude: peak joint torque of hip, knee [N m].
    """
    sim = Simulator(truth, SimConfig(actuators='hyposea', harness=HarnessConfig(enabled=True)))
    sim.reset('hung')
    readings = _Readings(sim, seed)
    ex = Excitation(ExcitationSettings(duration=duration, fade=1.0, amplitude=amplitude))
    loops = {n: HypoSeaTorqueController(truth.actuators[n]) for n in ACTUATOR_NAMES}
    readings.poll(sim)
    for _ in range(round(duration / 1e-3)):
        latest = readings.latest
        if len(latest) < len(ACTUATOR_NAMES):
            sim.step(dict.fromkeys(ACTUATOR_NAMES, 0.0))
            readings.poll(sim)
            continue
        # the guard on the exact joint state, as in jimi_sim's harness test
        hip, knee = (sim.actuator_truth(n) for n in ACTUATOR_NAMES)
        joints = (
            JointSample(hip.joint_angle, hip.joint_velocity, hip.spring_deflection),
            JointSample(knee.joint_angle, knee.joint_velocity, knee.spring_deflection),
        )
        tau = ex.torques(sim.t, joints, sim.t)
        u = {}
        for (name, loop), tau_j in zip(loops.items(), tau, strict=True):
            cmd = loop.step(sim.t, tau_j, latest[name])
            u[name] = 0.0 if cmd.mode == MODE_DISABLED else cmd.v_md
        sim.step(u)
        readings.poll(sim)
    return readings.record(prior, f'harness seed {seed}')


def hopping_record(
    truth: RobotParams, prior: RobotParams, duration: float = 8.0, seed: int = 0
) -> tuple[RobotRecord, int]:
    """Hopping in place under the centroidal controller; also returns the hops made.

    The torque loops run at 1 kHz on the boards' readings; the simulator at 0.5 ms steps.
    """
    plant = JimiSimPlant(truth, actuators='hyposea', initial='standing', substeps=2)
    sim = plant.sim
    ctrl = CentroidalController(truth, offline_gains(hyposea=True))
    ctrl.arm(True)
    loops = {n: HypoSeaTorqueController(truth.actuators[n]) for n in ACTUATOR_NAMES}
    readings = _Readings(sim, seed)
    readings.poll(sim)
    hops = 0
    for _ in range(round(duration / 1e-3)):
        tau, status = ctrl.step(plant.t, plant.state())
        u = dict.fromkeys(ACTUATOR_NAMES, 0.0)
        if len(readings.latest) == len(ACTUATOR_NAMES):
            for k, (name, loop) in enumerate(loops.items()):
                cmd = loop.step(sim.t, float(tau[k]), readings.latest[name])
                u[name] = 0.0 if cmd.mode == MODE_DISABLED else cmd.v_md
        sim.step(u)
        sim.step(u)
        readings.poll(sim)
        hops = status.hop_count
        if sim.fallen:
            break
    return readings.record(prior, f'hopping seed {seed}'), hops


def write_bag(
    record: RobotRecord, prior: RobotParams, path: Path, bus_voltage: float = 42.0
) -> None:
    """The record as a bag of the sysid profile: actuator states and the torso's Vicon pose.

    The torso's pose is put back together from the record's base (its CoM frame a above the
    hip), so reading the bag gives the same base.
    """
    streams: dict[str, Iterable[StateSample]] = {}
    for name, a in record.actuators.items():
        p = prior.actuators[name]
        joint = a.joint_angle(p.G_er, p.G_je)
        streams[name] = [
            StateSample(
                t=float(a.t[k]),
                sequence=k,
                rotor_angle=float(a.rotor_angle[k]),
                spring_deflection=float(a.spring_deflection[k]),
                joint_angle=float(joint[k]),
                spring_torque=float(spring_torque(float(a.spring_deflection[k]), p)),
                motor_current=float(a.motor_current[k]),
                bus_voltage=bus_voltage,
                applied_duty=float(a.applied_voltage[k]) / bus_voltage,
            )
            for k in range(a.t.size)
        ]
    b = record.base
    a_body = prior.body.a
    body = [
        PlanarPose(
            float(t),
            float(x - a_body * math.sin(th)),
            float(z + a_body * math.cos(th)),
            float(th),
        )
        for t, x, z, th in zip(b.t, b.x_hip, b.z_hip, b.theta_body, strict=True)
    ]
    write_actuator_bag(path, streams, {'body': body})
