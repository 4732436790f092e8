"""Foot contact of the robot state estimator: stance / flight and the published flag.

- Touchdown when the filter's foot is at the ground (height below contact_height) and comes
  down faster than touchdown_speed, or rests there (not rising faster than contact_speed)
  with a positive contact force; lift-off, once the rigid-contact force that the measured
  joint torques (joint_states effort) imply has carried the robot (above contact_force), when
  it drops below liftoff_force, or when a Vicon pose captured in this stance alone puts the
  foot above liftoff_height. Each change needs contact_samples consecutive joint samples
  (debounce), and a touchdown min_flight after the lift-off unless the foot is below
  -liftoff_height.
- The published contact flag: that decision (base_model 'momentum'), or the foot's height and
  speed against contact_height / contact_speed ('kinematic'); unknown while the pose is stale.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from jimi_common.contact import Contact
from jimi_estimator.robot_state_config import StateConfig

FloatArray = NDArray[np.float64]
# the names the estimator's callers import (jimi_estimator.robot_state re-exports them)
CONTACT_UNKNOWN, CONTACT_FLIGHT, CONTACT_STANCE = Contact.UNKNOWN, Contact.FLIGHT, Contact.STANCE


class ContactDetector:
    """The debounced stance / flight state, and the contact flag and force of the output."""

    def __init__(self, config: StateConfig):
        self.c = config
        self.momentum = config.base_model == 'momentum'
        self.stance = False
        self.stance_t = -math.inf  # joint time of the last touchdown [s]
        self.flight_t = -math.inf  # joint time of the last lift-off [s]
        self.loaded = False  # the contact force reached contact_force in this stance
        self.pending = 0  # consecutive samples disagreeing with the contact state
        self.grf = np.full(2, np.nan)  # torque-implied ground force on the foot [N]

    def restart(self, t: float, stance: bool) -> None:
        """The EKF (re)starts at the joint time t, in stance or flight."""
        self.stance, self.pending, self.loaded = stance, 0, False
        self.stance_t = t

    def update(
        self, t: float, foot_z: float, foot_vz: float, vicon_foot_z: float, pose_t: float | None
    ) -> bool:
        """One joint sample's decision; True at a touchdown.

        foot_z, foot_vz: the filter's foot height [m] and rate [m/s]; vicon_foot_z: the foot
        height of the newest pose alone [m], pose_t: that pose's capture time [s].
        """
        c = self.c
        fz = float(self.grf[1])
        if self.stance:
            # The filter pins the foot in stance, so the height evidence is the newest Vicon
            # pose's own (latency-late) foot height; the contact force ends a stance at once.
            # (only a pose captured in this stance counts: one from before touchdown is high)
            vicon_high = (
                vicon_foot_z > c.liftoff_height and pose_t is not None and pose_t > self.stance_t
            )
            # The force ends a stance only once it carried the robot: a touchdown declared a
            # little early, or stiff actuators still on flight torques, pull (f_z < 0) at first.
            self.loaded = self.loaded or (math.isfinite(fz) and fz >= c.contact_force)
            other = vicon_high or (self.loaded and fz < c.liftoff_force)
        else:
            # At the ground and coming down (an impact), or resting on it and pushing; right
            # after lift-off the foot is still at the ground but rises and pulls (f_z < 0).
            pushing = not math.isfinite(fz) or fz >= c.liftoff_force
            settled = t - self.flight_t >= c.min_flight
            other = foot_z <= c.contact_height and (
                (settled and foot_vz <= -c.touchdown_speed)
                or (settled and pushing and foot_vz <= c.contact_speed)
                or foot_z <= -c.liftoff_height  # well below the ground: on it, whatever v says
            )
        self.pending = self.pending + 1 if other else 0
        if self.pending < c.contact_samples:
            return False
        self.stance = not self.stance
        self.pending = 0
        self.loaded = False
        if self.stance:
            self.stance_t = t
            return True
        self.flight_t = t
        return False

    def output(self, foot_z: float, foot_vz: float, pose_stale: int) -> tuple[int, FloatArray]:
        """Contact flag and ground force [N] of the output (foot height [m], rate [m/s]).

        pose_stale: non-zero when the pose is stale (the flag is then unknown).
        """
        c = self.c
        grf = np.full(2, np.nan)
        if self.momentum:
            contact = CONTACT_STANCE if self.stance else CONTACT_FLIGHT
            grf = self.grf.copy() if self.stance else np.where(np.isnan(self.grf), np.nan, 0.0)
        else:
            contact = (
                CONTACT_STANCE
                if foot_z <= c.contact_height and abs(foot_vz) <= c.contact_speed
                else CONTACT_FLIGHT
            )
        if pose_stale:
            contact = CONTACT_UNKNOWN
        return contact, grf
