"""Seeded sensor models: board status stream and Vicon (thesis 4.7 Table 4.1, 7.2, 8.1).

- Board status (per actuator, `status_rate`, default 1 kHz): rotor and hypocycloid encoders
  quantized to `encoder_counts` per revolution (quantization, not Gaussian noise, 6.2.3),
  motor current with Gaussian noise, sample-time jitter, packet loss with probability
  `status_loss`. Encoder counts are absolute from the reset pose (the board zero).
- Vicon (`vicon_rate`, default 500 Hz): per body ('body', 'thigh', 'shank') the pose of the
  link's CoM frame (origin at the link CoM, axes of the link: local z along the link towards
  the head), with position / angle noise, a latency uniform in [latency_min, latency_max]
  (5-10 ms, 8.1), occlusion windows per body, and frame loss. Poses are produced in `world`
  and in the Vicon frame of the tilted backboard (vicon_R_world = Rz(yaw) Rx(-theta_B), 7.2,
  the world origin at `vicon_origin`), which is what jimi_hardware.vicon_frames.ViconToWorld
  undoes. With `backboard_markers`, the four backboard markers (static, with position noise
  per frame) for the bridge's frame calibration (jimi_hardware.vicon_calibration).

With `SensorConfig.enabled = False` every reading is exact (no quantization, noise, loss,
jitter or latency).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
import math

import numpy as np
import pinocchio as pin

from jimi_description.params import ACTUATOR_NAMES
from jimi_hardware.vicon_calibration import DEFAULT_MARKER_NAMES, Backboard
from jimi_hardware.vicon_frames import rot_x, rot_y, rot_z
from jimi_sim.physics.config import SensorConfig
from jimi_sim.physics.simulator import Simulator
from jimi_sim.physics.types import ActuatorTruth, FloatArray

VICON_BODIES = ('body', 'thigh', 'shank')
_LINK_FRAMES = {'body': 'body_com', 'thigh': 'thigh_com', 'shank': 'shank_com'}
_TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class StatusReading:
    """One board status sample as a board measures it (fields of jimi_msgs/ActuatorState)."""

    name: str
    sequence: int  # increments per sample taken, also for lost ones (gaps = loss)
    stamp: float  # sim time the sample was taken, jitter included [s]
    rotor_count: int  # raw rotor encoder count since reset
    hypo_count: int  # raw hypocycloid (spring deflection) encoder count
    rotor_angle: float  # theta_r [rad] = count 2 pi / N (quantized)
    rotor_velocity: float  # [rad/s], from the board's estimator (exact here)
    spring_deflection: float  # theta_e [rad] (quantized)
    joint_angle: float  # (theta_r / G_er - theta_e) / G_je [rad] (4.31) from the readings
    spring_torque: float  # tau_ee(theta_e) [N m] (4.4) of the quantized deflection
    motor_current: float  # [A], noisy
    bus_voltage: float  # [V]
    applied_duty: float  # [-1, 1]
    applied_voltage: float  # [V]
    joint_velocity: float  # [rad/s] exact (the JointState velocity)
    joint_torque: float  # G_je tau_ee [N m]


@dataclass(frozen=True)
class ViconReading:
    """One body pose of a Vicon frame."""

    body: str
    frame_number: int
    capture_time: float  # sim time the pose refers to [s]
    delivery_time: float  # sim time it becomes available (capture + latency) [s]
    occluded: bool  # True: no pose (Tracker sends zeros)
    position: FloatArray  # world [m] (3)
    rotation: FloatArray  # world_R_link (3x3)
    vicon_position: FloatArray  # Vicon frame [m] (3)
    vicon_rotation: FloatArray  # vicon_R_link (3x3)


class SensorSuite:
    """Draws sensor readings from a Simulator; call `poll()` after every sim step."""

    def __init__(self, sim: Simulator, config: SensorConfig, seed: int = 0) -> None:
        """Seeded models for `sim`; refuse bad settings (SimConfigError)."""
        config.validate()
        self.sim = sim
        self.config = config
        self._rng = np.random.default_rng(seed)
        self._status_period = 1.0 / config.status_rate
        self._vicon_period = 1.0 / config.vicon_rate
        self._next_status = 0.0
        self._next_vicon = 0.0
        self._sequence = dict.fromkeys(ACTUATOR_NAMES, 0)
        self._frame = 0
        self._pending: deque[ViconReading] = deque()
        self._frame_ids = {b: sim.jimi.model.getFrameId(f) for b, f in _LINK_FRAMES.items()}
        self._data = sim.jimi.model.createData()
        self.vicon_R_world = rot_z(config.vicon_yaw) @ rot_x(-config.backboard_tilt)
        self.vicon_p_origin = np.asarray(config.vicon_origin, dtype=float)
        self._markers = (
            [
                (name, self.to_vicon(p))
                for name, p in zip(
                    DEFAULT_MARKER_NAMES, Backboard().world_positions().values(), strict=True
                )
            ]
            if config.backboard_markers
            else []
        )
        self.lost_status = 0
        self.lost_vicon = 0

    def reset(self) -> None:
        """Restart the streams at the simulator's current time."""
        self._next_status = self.sim.t
        self._next_vicon = self.sim.t
        self._pending.clear()

    # -- board status ----------------------------------------------------------------------
    def _quantize(self, angle: float, counts: int) -> tuple[int, float]:
        if not (self.config.enabled and self.config.encoder_quantization):
            return round(angle * counts / _TWO_PI), angle
        count = math.floor(angle * counts / _TWO_PI)
        return count, count * _TWO_PI / counts

    def status(self, name: str, truth: ActuatorTruth | None = None) -> StatusReading | None:
        """A status sample of actuator `name` now, or None if this packet is lost.

        truth: the simulator's actuator_truth(name) at this instant, if the caller has it.
        """
        from jimi_description.hyposea import spring_torque

        cfg = self.config
        truth = truth if truth is not None else self.sim.actuator_truth(name)
        self._sequence[name] += 1
        seq = self._sequence[name]
        if cfg.enabled and cfg.status_loss > 0.0 and self._rng.random() < cfg.status_loss:
            self.lost_status += 1
            return None
        p = self.sim.robot.actuators.get(name)
        counts = cfg.encoder_counts or (p.encoder_counts if p is not None else 8192)
        rc, th_r = self._quantize(truth.rotor_angle, counts)
        hc, th_e = self._quantize(truth.spring_deflection, counts)
        current = truth.motor_current
        stamp = self.sim.t
        if cfg.enabled:
            current += cfg.current_noise_std * float(self._rng.standard_normal())
            stamp += cfg.status_jitter_std * float(self._rng.standard_normal())
        if p is not None and self.sim.config.actuators == 'hyposea':
            th_j = (th_r / p.G_er - th_e) / p.G_je
            tau_ee = float(spring_torque(th_e, p))
            tau_j = p.G_je * tau_ee
        else:  # ideal actuators: report the joint directly
            th_j, tau_ee, tau_j = truth.joint_angle, truth.joint_torque, truth.joint_torque
        return StatusReading(
            name=name,
            sequence=seq,
            stamp=stamp,
            rotor_count=rc,
            hypo_count=hc,
            rotor_angle=th_r,
            rotor_velocity=truth.rotor_velocity,
            spring_deflection=th_e,
            joint_angle=th_j,
            spring_torque=tau_ee,
            motor_current=current,
            bus_voltage=truth.bus_voltage,
            applied_duty=truth.applied_duty,
            applied_voltage=truth.applied_voltage,
            joint_velocity=truth.joint_velocity,
            joint_torque=tau_j,
        )

    def status_due(self) -> bool:
        """True (once per status period) when a status sample is due at the current time."""
        if self.sim.t + 1e-12 >= self._next_status:
            self._next_status += self._status_period
            if self._next_status <= self.sim.t:  # we fell behind (large dt): catch up
                self._next_status = self.sim.t + self._status_period
            return True
        return False

    # -- Vicon -----------------------------------------------------------------------------
    def _capture(self) -> None:
        cfg = self.config
        model = self.sim.jimi.model
        pin.framesForwardKinematics(model, self._data, self.sim.q)
        self._frame += 1
        t = self.sim.t
        if cfg.enabled and cfg.vicon_loss > 0.0 and self._rng.random() < cfg.vicon_loss:
            self.lost_vicon += 1
            return
        latency = (
            float(self._rng.uniform(cfg.vicon_latency_min, cfg.vicon_latency_max))
            if cfg.enabled
            else 0.0
        )
        for body, fid in self._frame_ids.items():
            oMf = self._data.oMf[fid]
            position = np.array(oMf.translation)
            rotation = np.array(oMf.rotation)
            if cfg.enabled:
                position = position + cfg.vicon_position_noise_std * self._rng.standard_normal(3)
                noise = cfg.vicon_angle_noise_std * float(self._rng.standard_normal())
                rotation = rotation @ rot_y(noise)
            occluded = cfg.enabled and any(t0 <= t < t1 for t0, t1 in cfg.occlusions.get(body, ()))
            self._pending.append(
                ViconReading(
                    body=body,
                    frame_number=self._frame,
                    capture_time=t,
                    delivery_time=t + latency,
                    occluded=occluded,
                    position=position,
                    rotation=rotation,
                    vicon_position=self.to_vicon(position),
                    vicon_rotation=self.vicon_R_world @ rotation,
                )
            )

    def to_vicon(self, world_position: FloatArray) -> FloatArray:
        """A world point [m] in the Vicon frame [m]."""
        return self.vicon_R_world @ world_position + self.vicon_p_origin

    def backboard_markers(self) -> list[tuple[str, FloatArray]]:
        """(Vicon object name, Vicon position [m]) of each backboard marker, noise drawn now."""
        cfg = self.config
        std = cfg.vicon_position_noise_std if cfg.enabled else 0.0
        return [(name, p + std * self._rng.standard_normal(3)) for name, p in self._markers]

    def vicon_now(self) -> list[ViconReading]:
        """Capture a frame now and deliver it at once, whatever the time.

        For a simulation whose time stands still (an emulator paused until the robot is
        armed): the cameras keep streaming the frozen robot.
        """
        before = len(self._pending)
        self._capture()
        out = [self._pending.pop() for _ in range(len(self._pending) - before)]
        out.reverse()
        return out

    def vicon(self) -> list[ViconReading]:
        """Capture a frame if one is due now and return every reading whose latency passed."""
        if self.sim.t + 1e-12 >= self._next_vicon:
            self._next_vicon += self._vicon_period
            if self._next_vicon <= self.sim.t:
                self._next_vicon = self.sim.t + self._vicon_period
            self._capture()
        out = []
        while self._pending and self._pending[0].delivery_time <= self.sim.t + 1e-12:
            out.append(self._pending.popleft())
        return out
