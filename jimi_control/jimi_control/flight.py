"""Flight phase: touch-down prediction, phase sigma, leg swing, foot placement, inverse dynamics.

Thesis 5.12-5.14 (touch-down time), 5.15 (sigma), 5.17-5.22 (swing), 5.3 (inverse dynamics).

The printed swing (5.17)-(5.22) does not meet its own boundary conditions: with
sigma = pi (t - t_LO) / T_F + pi/2 (5.15) it starts at the mid-point, and (5.18) starts at
(l_TD + l_LO) / 2. We keep its intent (a half-cosine sweep of the virtual leg angle from its
lift-off value to the touch-down target, and a leg length that retracts mid-flight with a second
harmonic) with boundary conditions that hold: sigma = pi (t - t_LO) / T_F in [0, pi],

    theta_l(sigma) = theta_LO + (theta_TD - theta_LO) (1 - cos sigma) / 2
    l_l(sigma)     = l_LO + (l_TD - l_LO) (1 - cos sigma) / 2 - l_r sin^2 sigma
                   = ... - l_r (1 - cos 2 sigma) / 2          (the 2nd harmonic, retraction l_r)

so the leg leaves and arrives with zero relative velocity, exactly at the targets.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np
from numpy.typing import NDArray

from jimi_control.dynamics import SELECTION, Snapshot

FloatArray = NDArray[np.float64]


def touchdown_com_height(leg_length_td: float, leg_angle_td: float, ground: float = 0.0) -> float:
    """Desired CoM height at touch-down y_cd^TD = y_f^TD + l_d cos theta_ld [m] (5.12)."""
    return ground + leg_length_td * math.cos(leg_angle_td)


def time_to_touchdown(z: float, zdot: float, z_td: float, gravity: float) -> float | None:
    """Remaining ballistic time until the CoM falls to z_td [s] (5.13-5.14), or None.

    The positive root of -g/2 t^2 + zdot t + (z - z_td) = 0; None when the CoM never reaches
    z_td (it is below z_td and rises too slowly to come back down through it).
    """
    disc = zdot * zdot + 2.0 * gravity * (z - z_td)
    if disc < 0.0:
        return None
    t = (zdot + math.sqrt(disc)) / gravity
    return t if t >= 0.0 else None


def flight_sigma(t_since_liftoff: float, flight_duration: float) -> float:
    """Flight phase sigma = pi (t - t_LO) / T_F, clamped to [0, pi] (5.15, corrected offset)."""
    if flight_duration <= 0.0:
        return math.pi
    return min(max(math.pi * t_since_liftoff / flight_duration, 0.0), math.pi)


@dataclass(frozen=True)
class SwingPoint:
    """Desired virtual leg (angle [rad], length [m]) and their first two time derivatives."""

    angle: float
    angle_rate: float
    angle_acc: float
    length: float
    length_rate: float
    length_acc: float


def swing_trajectory(
    sigma: float,
    sigma_rate: float,
    angle_lo: float,
    angle_td: float,
    length_lo: float,
    length_td: float,
    retraction: float,
) -> SwingPoint:
    """The leg swing at phase sigma [rad] advancing at sigma_rate [rad/s] (see module doc)."""
    s, c = math.sin(sigma), math.cos(sigma)
    s2, c2 = math.sin(2.0 * sigma), math.cos(2.0 * sigma)
    da, dl = angle_td - angle_lo, length_td - length_lo
    w2 = sigma_rate * sigma_rate
    return SwingPoint(
        angle=angle_lo + da * (1.0 - c) / 2.0,
        angle_rate=da * s / 2.0 * sigma_rate,
        angle_acc=da * c / 2.0 * w2,
        length=length_lo + dl * (1.0 - c) / 2.0 - retraction * s * s,
        length_rate=(dl * s / 2.0 - retraction * s2) * sigma_rate,
        length_acc=(dl * c / 2.0 - 2.0 * retraction * c2) * w2,
    )


def foot_placement_angle(
    com_speed: float,
    speed_target: float,
    stance_time: float,
    leg_length: float,
    gain: float,
    max_angle: float,
    bias: float = 0.0,
) -> float:
    """Touch-down virtual leg angle placing the foot by Raibert's rule [rad].

    Foot ahead of the CoM by x_f = v T_S / 2 + k (v - v_d) + bias [m] (the neutral point, a
    correction on the speed error and an integral term kept by the caller), expressed as the
    leg angle asin(x_f / l), clamped to +-max_angle.
    """
    offset = com_speed * stance_time / 2.0 + gain * (com_speed - speed_target) + bias
    ratio = max(min(offset / leg_length, math.sin(max_angle)), -math.sin(max_angle))
    return math.asin(ratio)


def polar_leg_acceleration(
    r: FloatArray, r_dot: FloatArray, angle_acc: float, length_acc: float
) -> FloatArray:
    """Cartesian acceleration of the leg vector r = (l sin th, -l cos th) [m/s^2]."""
    length = float(np.hypot(*r))
    th = math.atan2(r[0], -r[1])
    l_dot = float(r @ r_dot) / length
    th_dot = float(r[0] * r_dot[1] - r[1] * r_dot[0]) / (length * length)
    s, c = math.sin(th), math.cos(th)
    ax = (
        length_acc * s + 2.0 * l_dot * c * th_dot - length * s * th_dot**2 + length * c * angle_acc
    )
    az = (
        -length_acc * c
        + 2.0 * l_dot * s * th_dot
        + length * c * th_dot**2
        + length * s * angle_acc
    )
    return np.array([ax, az])


def leg_from_polar(
    angle: float, angle_rate: float, length: float, length_rate: float
) -> tuple[FloatArray, FloatArray]:
    """Leg vector r = (l sin th, -l cos th) [m] and dr/dt [m/s]: the inverse of leg_polar_state."""
    s, c = math.sin(angle), math.cos(angle)
    r = np.array([length * s, -length * c])
    r_dot = np.array(
        [length_rate * s + length * c * angle_rate, -length_rate * c + length * s * angle_rate]
    )
    return r, r_dot


def leg_polar_state(r: FloatArray, r_dot: FloatArray) -> tuple[float, float, float, float]:
    """(angle, angle_rate, length, length_rate) of the leg vector [rad, rad/s, m, m/s]."""
    length = float(np.hypot(*r))
    th = math.atan2(r[0], -r[1])
    l_dot = float(r @ r_dot) / length
    th_dot = float(r[0] * r_dot[1] - r[1] * r_dot[0]) / (length * length)
    return th, th_dot, length, l_dot


def flight_torques(
    snap: Snapshot, leg_acc: FloatArray, torque_limit: FloatArray, damping: float = 1e-3
) -> FloatArray:
    """Joint torques giving the leg (foot - CoM) the acceleration leg_acc [m/s^2] (5.3).

    In flight M qdd + h = S^T tau and the leg accelerates as J_r qdd + Jdot_r v with
    J_r = J_foot - J_com, so (J_r M^-1 S^T) tau = leg_acc - Jdot_r v + J_r M^-1 h; solved by
    damped least squares (finite near a straight-leg singularity), clipped to the limits.
    """
    J_r = snap.J_foot - snap.J_com
    jdv = snap.Jdot_v_foot - snap.Jdot_v_com
    Minv_St = np.linalg.solve(snap.M, SELECTION.T)
    Minv_h = np.linalg.solve(snap.M, snap.h)
    A = J_r @ Minv_St
    b = leg_acc - jdv + J_r @ Minv_h
    tau = np.linalg.solve(A.T @ A + damping * np.eye(2), A.T @ b)
    return np.clip(tau, -torque_limit, torque_limit)
