"""Read-only value types the simulator core hands out (SI units, world x-z plane)."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np
from numpy.typing import NDArray

from jimi_common.contact import Contact

FloatArray = NDArray[np.float64]


class ContactMode(IntEnum):
    """Hybrid mode of the foot."""

    FLIGHT = 0
    STICK = 1  # rigid non-slipping point contact (3.34)
    SLIP = 2  # rigid normal contact, Coulomb sliding at the cone edge (friction_slip)
    SOFT = 3  # spring-damper ground (3.30-3.31), loaded
    SOFT_FREE = 4  # soft ground, foot below its anchor but unloaded (rebounding): no force


class EventKind(IntEnum):
    """Kinds of contact events (values shared with jimi_msgs/ContactEvent)."""

    TOUCHDOWN = 1
    LIFTOFF = 2
    FRICTION_VIOLATION = 3  # stance force or impact impulse outside the friction cone
    SLIP_START = 4
    SLIP_STOP = 5
    WALL_COLLISION = 6  # the foot ran into the side of a terrain box
    PUSH = 7
    BUS_OVERVOLTAGE = 8  # bus voltage above an actuator's max_voltage (regeneration, 4.6.4)
    SOFT_UNLOAD = 9  # internal: the soft-ground force reached zero (not recorded)
    SOFT_RELOAD = 10  # internal: the soft-ground force became positive again (not recorded)
    ZENO = 11  # event storm in one step (grazing / stick-slip chatter): finished without events
    FALL = 12  # a joint (knee, hip) or the head went below the terrain: the robot has fallen


@dataclass(frozen=True)
class ContactEvent:
    """One event, located in time by root finding (touch-down, lift-off, slip)."""

    kind: EventKind
    t: float  # sim time [s]
    foot_x: float  # [m], world
    foot_z: float  # [m], world
    impulse_x: float = 0.0  # impact impulse on the foot [N s] (touch-down), or force [N]
    impulse_z: float = 0.0  # [N s] / [N]
    energy_loss: float = 0.0  # kinetic energy lost in the impact [J] (>= 0)
    friction_ratio: float = 0.0  # |F_x| / (mu F_z): > 1 = outside the cone [-]
    detail: str = ''

    @classmethod
    def friction_violation(
        cls,
        t: float,
        foot: tuple[float, float],
        force: tuple[float, float],
        ratio: float,
        why: str,
    ) -> ContactEvent:
        """A FRICTION_VIOLATION at foot (x, z) [m]: force [N] or impulse [N s] (x, z), ratio."""
        return cls(EventKind.FRICTION_VIOLATION, t, *foot, *force, 0.0, ratio, why)


@dataclass(frozen=True)
class SimState:
    """A full initial/saved state in model coordinates (jimi_description.model).

    q = [x_hip, z_hip, theta_body, hip, knee] [m, m, rad, rad, rad], v its rates.
    actuators: per name (current [A], rotor angle [rad], rotor velocity [rad/s]); missing
    actuators start with zero current, zero spring deflection and the joint's velocity.
    """

    q: tuple[float, ...]
    v: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 0.0)
    contact: str = 'flight'  # 'flight' or 'stance'
    actuators: dict[str, tuple[float, float, float]] = field(default_factory=dict)
    bus_voltage: float = 0.0  # [V]; 0 = the nominal supply voltage


@dataclass(frozen=True)
class Energies:
    """Energies [J] now, and the work/dissipation integrated since reset [J]."""

    kinetic: float  # links, 1/2 v^T M v
    potential: float  # gravity, m g z_com
    spring: float  # HypoSEA springs V_e (4.8)
    inductor: float  # 1/2 L_m i_m^2
    rotor_kinetic: float  # 1/2 I_r thetadot_r^2
    ground: float  # soft-ground spring 1/2 K_GP |d|^2 (part of contact_work, not of total)
    work_in: float  # electrical input sum v_a i_m dt (hyposea) or joint torque work (ideal)
    dissipated: float  # resistance, viscous/dry friction (>= 0)
    contact_work: float  # work of the ground force on the foot (slip friction, soft ground)
    external_work: float  # pushes
    impact_loss: float  # kinetic energy removed by the impact maps (>= 0)

    @property
    def total(self) -> float:
        """Stored energy of the robot: kinetic + potential + springs + inductors + rotors [J]."""
        return self.kinetic + self.potential + self.spring + self.inductor + self.rotor_kinetic

    @property
    def balance(self) -> float:
        """Total - (work_in + contact_work + external_work - dissipated - impact_loss) [J].

        Constant in time when the energy bookkeeping is right (the tests check it).
        """
        return self.total - (
            self.work_in
            + self.contact_work
            + self.external_work
            - self.dissipated
            - self.impact_loss
        )


@dataclass(frozen=True)
class Powers:
    """Instantaneous powers [W] at the current state and input."""

    input: float  # electrical (hyposea) or joint torque (ideal) input
    dissipation: float  # resistance + frictions (>= 0)
    contact: float  # ground force . foot velocity
    external: float  # push force . torso CoM velocity
    joint_hip: float  # joint torque x joint velocity, hip
    joint_knee: float  # knee


@dataclass(frozen=True)
class ActuatorTruth:
    """Exact state of one simulated HypoSEA (what an ideal board would measure)."""

    name: str
    motor_current: float  # i_m [A]
    rotor_angle: float  # theta_r [rad]
    rotor_velocity: float  # [rad/s]
    spring_deflection: float  # theta_e [rad]
    spring_torque: float  # tau_ee (4.4) [N m]
    joint_angle: float  # theta_j [rad]
    joint_velocity: float  # [rad/s]
    joint_torque: float  # torque on the joint incl. joint friction [N m]
    applied_voltage: float  # [V]
    applied_duty: float  # [-1, 1]
    bus_voltage: float  # [V]


@dataclass(frozen=True)
class RobotStateData:
    """The fields of jimi_msgs/RobotState (without header), from ground truth."""

    theta_shank: float
    theta_thigh: float
    theta_body: float
    foot_x: float
    foot_z: float
    theta_shank_rate: float
    theta_thigh_rate: float
    theta_body_rate: float
    foot_x_rate: float
    foot_z_rate: float
    knee_angle: float
    hip_angle: float
    knee_rate: float
    hip_rate: float
    total_mass: float
    com_x: float
    com_z: float
    com_x_rate: float
    com_z_rate: float
    p_cx: float
    p_cz: float
    l_c: float
    leg_angle: float
    leg_length: float
    leg_angle_rate: float
    leg_length_rate: float
    contact: Contact  # FLIGHT or STANCE
    grf_x: float
    grf_z: float
