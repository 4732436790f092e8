"""The HypoSEA nonlinear spring and gearing (thesis 4.1-4.10, 4.19-4.31).

The hypocycloid mechanism stretches a linear spring K_e by l_d = 2 r (1 - cos theta_e) on top of
a pretension l_p, so the torque about the hypocycloid axis is

    tau_ee(theta_e) = K_e 2 r sin(theta_e) (2 r (1 - cos theta_e) + l_p)          (4.4)

with stored energy V_e = K_e/2 (l_d + l_p)^2 - K_e/2 l_p^2, whose derivative is (4.4), and the
incremental stiffness dtau_ee/dtheta_e (4.10, 6.2.3). All angles [rad], torques [N m].
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from jimi_description.params import HypoSeaParams

FloatArray = NDArray[np.float64]


def spring_extension(theta_e: ArrayLike, p: HypoSeaParams) -> FloatArray:
    """Spring stretch beyond pretension l_d = 2 r (1 - cos theta_e) [m] (4.1)."""
    return 2.0 * p.r * (1.0 - np.cos(np.asarray(theta_e, dtype=float)))


def spring_torque(theta_e: ArrayLike, p: HypoSeaParams) -> FloatArray:
    """Torque tau_ee of the elastic element at deflection theta_e [N m] (4.4)."""
    th = np.asarray(theta_e, dtype=float)
    return p.K_e * 2.0 * p.r * np.sin(th) * (2.0 * p.r * (1.0 - np.cos(th)) + p.l_p)


def spring_energy(theta_e: ArrayLike, p: HypoSeaParams) -> FloatArray:
    """Elastic energy stored beyond the pretension, V_e(theta_e) [J] (4.8); V_e(0) = 0."""
    stretch = spring_extension(theta_e, p)
    return 0.5 * p.K_e * ((stretch + p.l_p) ** 2 - p.l_p**2)


def spring_stiffness(theta_e: ArrayLike, p: HypoSeaParams) -> FloatArray:
    """Incremental stiffness dtau_ee/dtheta_e [N m/rad] (4.10, 6.2.3)."""
    th = np.asarray(theta_e, dtype=float)
    r, K = p.r, p.K_e
    return (
        8.0 * K * r**2 * np.sin(th) ** 2
        + (4.0 * K * r**2 + 2.0 * K * p.l_p * r) * np.cos(th)
        - 4.0 * K * r**2
    )


class SpringTable:
    """Monotone lookup table inverting (4.4): desired torque -> deflection (thesis 4.5).

    The torque curve is monotone on [-theta_max, theta_max] as long as the stiffness stays
    positive there; the constructor checks that and refuses a range where it is not.
    """

    def __init__(self, p: HypoSeaParams, theta_max: float | None = None, size: int = 4001):
        """Tabulate tau_ee on [-theta_max, theta_max] (default: p.max_deflection)."""
        limit = p.max_deflection if theta_max is None else theta_max
        self.theta = np.linspace(-limit, limit, size)
        self.torque = spring_torque(self.theta, p)
        if np.any(np.diff(self.torque) <= 0.0):
            raise ValueError(
                f'spring torque is not monotone on +-{limit} rad; lower max_deflection'
            )
        self.torque_min = float(self.torque[0])
        self.torque_max = float(self.torque[-1])

    def deflection(self, torque: ArrayLike) -> FloatArray:
        """Deflection theta_e [rad] giving the torque [N m], clamped into the table's range."""
        return np.interp(np.asarray(torque, dtype=float), self.torque, self.theta)


def joint_angle(theta_r: ArrayLike, theta_e: ArrayLike, p: HypoSeaParams) -> FloatArray:
    """Joint angle theta_j = (theta_r / G_er - theta_e) / G_je [rad] (4.31, 6.43)."""
    return (np.asarray(theta_r, dtype=float) / p.G_er - np.asarray(theta_e, dtype=float)) / p.G_je


def rotor_angle(theta_j: ArrayLike, theta_e: ArrayLike, p: HypoSeaParams) -> FloatArray:
    """Rotor angle theta_r = G_er (G_je theta_j + theta_e) [rad], the inverse of joint_angle."""
    return p.G_er * (p.G_je * np.asarray(theta_j, dtype=float) + np.asarray(theta_e, dtype=float))
