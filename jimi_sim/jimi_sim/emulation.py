"""Protocol-level swap without ROS: the simulated robot behind emulated boards and Vicon.

- `SharedRobot` is one Simulator (hyposea, duty input) shared by the boards: each board's
  `RobotBoardPhysics` (jimi_hardware.board_emulator_core.BoardPhysics) sets its actuator's duty
  and advances the simulation to the latest time any board asked for, under a lock (each
  EmulatedBoard runs its own thread). Readings are the simulator's truth, quantized by the
  encoders (incremental counts from the power-up pose) with current noise.
- `ViconStreamer` encodes the SensorSuite's Vicon-frame poses with jimi_hardware.vicon_stream
  (Tracker UDP object stream; occluded bodies as all-zero poses) and sends them by UDP.

The codecs are jimi_driver's (protocol.py, vicon_stream.py): no wire format is written here.
"""

from __future__ import annotations

from collections.abc import Callable
import math
import socket
import threading
import time

import numpy as np

from jimi_description.params import ACTUATOR_NAMES, RobotParams
from jimi_hardware.board_config import BoardConfig, Calibration
from jimi_hardware.board_emulator_core import MotorSample
from jimi_hardware.vicon_stream import ViconFrame, ViconItem, encode_frame
from jimi_sim.physics.config import SimConfig
from jimi_sim.physics.sensors import VICON_BODIES, SensorSuite, ViconReading
from jimi_sim.physics.simulator import Simulator
from jimi_sim.physics.types import FloatArray
from jimi_sim.physics.warm_cache import warm_up

_TWO_PI = 2.0 * math.pi


class SharedRobot:
    """One simulated robot advanced by several boards' threads (thread-safe)."""

    def __init__(self, robot: RobotParams, config: SimConfig, initial_state: str = 'standing'):
        """Build the simulator (forced to hyposea actuators with duty input) and its sensors."""
        from dataclasses import replace

        config = replace(config, actuators='hyposea', hyposea_input='duty')
        self.robot = robot
        warm_up(robot, config)  # not at the first step after unpausing: see warm_cache
        self.sim = Simulator(robot, config)
        self.sim.reset(initial_state)
        self.sensors = SensorSuite(self.sim, config.sensors, config.seed)
        # Vicon frame 1 is captured at 0 s, so frame n at (n - 1) / vicon_rate: the frame
        # counter is a clock (vicon_bridge stamp_frame_period under lockstep)
        self.vicon_out: list[ViconReading] = list(self.sensors.vicon())
        self.lock = threading.Lock()
        # Free-running, the frames go out from the physics' own thread as they are delivered:
        # an executor timer sending them fell to ~40 Hz when the emulator was busy.
        self.on_vicon: Callable[[list[ViconReading]], object] | None = None
        self.duty = dict.fromkeys(ACTUATOR_NAMES, 0.0)
        self.target = 0.0  # latest sim time any board asked for [s]
        self.board_time = dict.fromkeys(ACTUATOR_NAMES, 0.0)  # each board's own time [s]
        self._rng = np.random.default_rng(config.seed + 1)
        self.faults = 0
        self.last_fault = ''
        # frozen: the boards keep answering with this state, time does not run (free-running
        # emulator started paused until the controller is armed)
        self.paused = False
        self.zero = {
            n: self.sim.actuator_truth(n).rotor_angle for n in ACTUATOR_NAMES
        }  # power-up rotor angles: the incremental encoders count from here [rad]

    def advance(self, name: str, dt: float, duty: float) -> None:
        """Board `name` applied `duty` for dt [s]: run the physics up to the newest time.

        The Vicon readings the steps deliver go to `on_vicon` (in this thread, after the lock)
        when it is set, else they wait for `take_vicon`.
        """
        delivered: list[ViconReading] = []
        with self.lock:
            self.duty[name] = max(-1.0, min(1.0, duty))
            if self.paused:
                return
            self.board_time[name] += dt
            self.target = max(self.board_time.values())
            step = self.sim.config.dt
            while self.sim.t + 0.5 * step <= self.target:
                try:
                    self.sim.step(self.duty)
                except (ValueError, RuntimeError) as exc:  # SimError: keep the boards alive
                    self.faults += 1
                    self.last_fault = str(exc)
                    self.target = self.sim.t
                    break
                delivered.extend(self.sensors.vicon())
            if self.on_vicon is None:
                self.vicon_out.extend(delivered)
                return
        if delivered:
            self.on_vicon(delivered)

    def sample(
        self, name: str, counts_per_rev: int, rotor_direction: int = 1, hypo_direction: int = 1
    ) -> MotorSample:
        """What board `name` reads now: encoder counts, noisy current, bus, rotor rate.

        The directions (+1/-1) are how the encoders are mounted: the boards file's
        rotor_direction / hypo_direction, which the driver applies to the counts to get back
        theta_r and theta_e; the rotor rate is reported in the rotor encoder's sense too.
        """
        with self.lock:
            truth = self.sim.actuator_truth(name)
            scale = counts_per_rev / _TWO_PI
            noise = self.sensors.config.current_noise_std if self.sensors.config.enabled else 0.0
            rotor = rotor_direction * (truth.rotor_angle - self.zero[name])
            return MotorSample(
                rotor_count=math.floor(rotor * scale),
                hypo_count=math.floor(hypo_direction * truth.spring_deflection * scale),
                motor_current=truth.motor_current + noise * float(self._rng.standard_normal()),
                bus_voltage=truth.bus_voltage,
                rotor_velocity=rotor_direction * truth.rotor_velocity,
            )

    def calibrations(self, boards: dict[str, BoardConfig]) -> dict[str, Calibration]:
        """The encoder calibration (8.4.4) the driver's routine would find on these boards.

        The emulated encoders count from the power-up pose (the rotor) and from zero spring
        torque (the hypocycloid), so the result is exact: spring_zero 0 and the joint offset
        that maps the power-up rotor angle back through (4.31). Only boards of this robot's
        actuators are given; board_time 0 (the emulated board clock starts at 0 s).
        """
        out = {}
        for name, cfg in boards.items():
            if name not in self.zero:
                continue
            act = self.robot.actuators[cfg.actuator]
            offset = self.zero[name] / (act.G_er * act.G_je)  # theta_r = raw + G_er G_je offset
            out[name] = Calibration(cfg.board_id, 0.0, offset, 0.0, time.time())
        return out

    def frozen_vicon(self) -> list[ViconReading]:
        """One Vicon frame of the robot while paused; none while it runs (the physics makes them).

        Its time stands still, the cameras do not.
        """
        with self.lock:
            return self.sensors.vicon_now() if self.paused else []

    def take_vicon(self) -> list[ViconReading]:
        """Vicon readings delivered since the last call."""
        with self.lock:
            out, self.vicon_out = self.vicon_out, []
            return out


class RobotBoardPhysics:
    """BoardPhysics of one actuator of a SharedRobot (plugged into an EmulatedBoard).

    Each board's status period advances its own time; the physics follows the newest, so
    one board streaming alone still runs the robot.
    """

    def __init__(
        self,
        shared: SharedRobot,
        name: str,
        counts_per_rev: int = 8192,
        rotor_direction: int = 1,
        hypo_direction: int = 1,
    ) -> None:
        """Plug actuator `name` of `shared`; encoder directions as in the boards file."""
        self.shared, self.name, self.counts = shared, name, counts_per_rev
        self.directions = (rotor_direction, hypo_direction)

    def step(self, dt: float, duty: float) -> MotorSample:
        """Apply `duty` for dt [s] (BoardPhysics protocol) and read the sensors."""
        self.shared.advance(self.name, dt, duty)
        return self.shared.sample(self.name, self.counts, *self.directions)


Markers = Callable[[], list[tuple[str, FloatArray]]]
"""Static single-marker objects of a frame: (Vicon name, Vicon position [m]) each."""


def tracker_frame(
    frame_number: int,
    readings: list[ViconReading],
    markers: list[tuple[str, FloatArray]] | None = None,
) -> ViconFrame:
    """A Tracker frame of one capture: every body (occluded: all-zero), then the markers.

    A single-marker object has a position and no orientation.
    """
    items = []
    by_body = {r.body: r for r in readings}
    for body in VICON_BODIES:
        r = by_body.get(body)
        if r is None or r.occluded:
            items.append(ViconItem(body, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)))
            continue
        R = r.vicon_rotation  # vicon_R_link = Rx(rx) Ry(ry) Rz(rz)
        ry = math.asin(max(-1.0, min(1.0, float(R[0, 2]))))
        rx = math.atan2(-float(R[1, 2]), float(R[2, 2]))
        rz = math.atan2(-float(R[0, 1]), float(R[0, 0]))
        mm = tuple(float(c) * 1e3 for c in r.vicon_position)
        items.append(ViconItem(body, (mm[0], mm[1], mm[2]), (rx, ry, rz)))
    for name, position in markers or ():
        x, y, z = (float(c) * 1e3 for c in position)
        items.append(ViconItem(name, (x, y, z), (0.0, 0.0, 0.0)))
    return ViconFrame(frame_number % (1 << 32), tuple(items))


class ViconStreamer:
    """Sends Tracker frames of Vicon readings to a UDP address (the bridge's port)."""

    def __init__(self, target: tuple[str, int], markers: Markers | None = None) -> None:
        """UDP socket towards target (host, port); `markers` adds static objects per frame."""
        self.target = target
        self.markers = markers
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sent = 0
        self.errors = 0

    def send(self, readings: list[ViconReading]) -> int:
        """Group readings by frame and send one datagram per frame; returns frames sent."""
        frames: dict[int, list[ViconReading]] = {}
        for r in readings:
            frames.setdefault(r.frame_number, []).append(r)
        for number in sorted(frames):
            try:
                markers = self.markers() if self.markers is not None else None
                frame = tracker_frame(number, frames[number], markers)
                self.sock.sendto(encode_frame(frame), self.target)
                self.sent += 1
            except OSError:
                self.errors += 1  # nobody listening: UDP semantics, counted
        return len(frames)

    def close(self) -> None:
        """Release the socket."""
        self.sock.close()
