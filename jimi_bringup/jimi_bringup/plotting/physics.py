"""The derived quantities of the dashboard (thesis Fig 3.8): energies, powers, diamonds.

Pure numpy / Pinocchio on arrays (one sample per row); no ROS. Units SI: rad, rad/s, m, N m,
J, W. Sign conventions are those of jimi_msgs (thesis angles, CCW positive).

- Link energies (3.6 "Mechanical Energy"): kinetic T = 1/2 v^T M(q) v and potential V = sum
  m_i g z_i of the Pinocchio model of jimi_description, at the RobotState's configuration.
- Spring energies V_ke, V_he (4.8) from the HypoSEA deflections; total E = T + V + V_ke + V_he.
- HypoSEA power split (4.19-4.24, G_je, G_er of each actuator): the elastic element carries
  tau_e, the joint tau_j = G_je tau_e and the rotor tau_e / G_er. From
  theta_j = (theta_r / G_er - theta_e) / G_je (4.31):
      rotor power   P_r = (tau_e / G_er) thetadot_r
      joint power   P_j = tau_j thetadot_j                      (delivered to the robot)
      spring power  P_e = tau_e thetadot_e = dV_e/dt            (stored in the spring)
  so P_r = P_j + P_e: the rotor's work goes into the spring or through it into the joint.
  Viscous joint power P_jv = b_j thetadot_j^2 (3.27-3.28, dissipated, >= 0).
- Motor feasibility diamonds (3.6, column 4): a motor on a fixed supply V delivers at rotor
  speed omega_r at most tau_m = K_T (V - K_T omega_r) / R_m and at least
  -K_T (V + K_T omega_r) / R_m; at the joint tau_j = G_je G_er tau_m. The diamond joins the
  stall torques +-G_je G_er K_T V / R_m (omega_r = 0) and the no-load speeds +-V / K_T
  (tau = 0). Its acceleration twin: I_r alpha_r = tau_m - tau_e / G_er with |tau_m| <= the
  peak motor torque K_T min(V / R_m, i_max), which joins +-G_je G_er tau_peak (alpha_r = 0) and
  +-tau_peak / I_r (tau_j = 0).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
import pinocchio as pin

from jimi_description.hyposea import spring_energy
from jimi_description.model import JimiModel, thesis_to_model, thesis_velocity_map
from jimi_description.params import HypoSeaParams

FloatArray = NDArray[np.float64]


def derivative(values: ArrayLike, t: ArrayLike) -> FloatArray:
    """Time derivative by central differences on (possibly irregular) samples (offline, 6.4.4).

    Second order inside, first order at the ends; repeated time stamps are merged first (their
    mean value), so a duplicated stamp never divides by zero. NaN for fewer than 2 samples.
    """
    y = np.asarray(values, dtype=np.float64)
    x = np.asarray(t, dtype=np.float64)
    if y.shape != x.shape:
        raise ValueError(f'derivative: values {y.shape} and t {x.shape} differ')
    if y.size < 2:
        return np.full(y.shape, np.nan)
    ux, inverse = np.unique(x, return_inverse=True)
    if ux.size < 2:
        return np.full(y.shape, np.nan)
    uy = np.bincount(inverse, weights=y) / np.bincount(inverse)
    return np.gradient(uy, ux, edge_order=1)[inverse]


@dataclass(frozen=True)
class LinkEnergies:
    """Kinetic T and potential V [J] of the links, one value per sample."""

    kinetic: FloatArray
    potential: FloatArray


def link_energies(jm: JimiModel, q_thesis: ArrayLike, qdot_thesis: ArrayLike) -> LinkEnergies:
    """T = 1/2 v^T M v and V (gravity) of each sample of thesis coordinates.

    ``q_thesis`` and ``qdot_thesis`` are (N, 5): [theta_s, theta_t, theta_b, x_f, z_f] [rad, m]
    and their rates [rad/s, m/s] (RobotState). V is m g z of the link CoMs above z = 0.
    """
    q_th = np.atleast_2d(np.asarray(q_thesis, dtype=np.float64))
    qd_th = np.atleast_2d(np.asarray(qdot_thesis, dtype=np.float64))
    if q_th.shape != qd_th.shape or q_th.shape[1] != 5:
        raise ValueError(f'link_energies: q {q_th.shape} and qdot {qd_th.shape} must be (N, 5)')
    data = jm.new_data()
    kinetic = np.empty(q_th.shape[0])
    potential = np.empty(q_th.shape[0])
    for i, (row, rate) in enumerate(zip(q_th, qd_th, strict=True)):
        if not (np.all(np.isfinite(row)) and np.all(np.isfinite(rate))):
            kinetic[i] = potential[i] = np.nan
            continue
        q = thesis_to_model(row[0], row[1], row[2], row[3], row[4], jm.params)
        v = np.linalg.solve(thesis_velocity_map(jm.params, q), rate)
        kinetic[i] = pin.computeKineticEnergy(jm.model, data, q, v)
        potential[i] = pin.computePotentialEnergy(jm.model, data, q)
    return LinkEnergies(kinetic, potential)


def spring_energies(theta_e: ArrayLike, p: HypoSeaParams) -> FloatArray:
    """V_e(theta_e) [J] of one HypoSEA (4.8), V_e(0) = 0."""
    return np.asarray(spring_energy(theta_e, p), dtype=np.float64)


@dataclass(frozen=True)
class ActuatorPowers:
    """The power split of one HypoSEA, per sample [W] (module doc), plus the rates used."""

    rotor: FloatArray  # P_r = tau_e thetadot_r / G_er
    joint: FloatArray  # P_j = tau_j thetadot_j
    spring: FloatArray  # P_e = tau_e thetadot_e
    viscous: FloatArray  # P_jv = b_j thetadot_j^2, dissipated
    rotor_velocity: FloatArray  # thetadot_r [rad/s]
    rotor_acceleration: FloatArray  # thetaddot_r [rad/s^2]
    joint_velocity: FloatArray  # thetadot_j [rad/s]
    spring_rate: FloatArray  # thetadot_e [rad/s]


def actuator_powers(
    t: ArrayLike,
    rotor_angle: ArrayLike,
    rotor_velocity: ArrayLike,
    spring_deflection: ArrayLike,
    spring_torque: ArrayLike,
    p: HypoSeaParams,
) -> ActuatorPowers:
    """Power split of one actuator from its ActuatorState samples.

    ``t`` [s]; ``rotor_velocity`` [rad/s] may be NaN (board without it): those samples are
    replaced by the central-difference derivative of ``rotor_angle`` [rad]. The joint rate is
    the kinematic one, thetadot_j = (thetadot_r / G_er - thetadot_e) / G_je (4.23-4.24, 4.31),
    with thetadot_e the central difference of ``spring_deflection`` [rad]; ``spring_torque``
    tau_e [N m] is the board's calibrated value.
    """
    tt = np.asarray(t, dtype=np.float64)
    omega_r = np.asarray(rotor_velocity, dtype=np.float64).copy()
    missing = ~np.isfinite(omega_r)
    if np.any(missing):
        omega_r[missing] = derivative(rotor_angle, tt)[missing]
    omega_e = derivative(spring_deflection, tt)
    omega_j = (omega_r / p.G_er - omega_e) / p.G_je
    tau_e = np.asarray(spring_torque, dtype=np.float64)
    return ActuatorPowers(
        rotor=tau_e * omega_r / p.G_er,
        joint=p.G_je * tau_e * omega_j,
        spring=tau_e * omega_e,
        viscous=p.b_j * omega_j**2,
        rotor_velocity=omega_r,
        rotor_acceleration=derivative(omega_r, tt),
        joint_velocity=omega_j,
        spring_rate=omega_e,
    )


@dataclass(frozen=True)
class Diamond:
    """The region |x| / x_max + |tau| / tau_max <= 1 of a torque-rate plane."""

    x_max: float  # vertex on the rate axis (tau = 0) [rad/s or rad/s^2]
    tau_max: float  # vertex on the torque axis (x = 0) [N m]

    def polygon(self) -> FloatArray:
        """The closed outline (5, 2): (x, tau) of the four vertices, the first repeated."""
        xm, tm = self.x_max, self.tau_max
        return np.array([[xm, 0.0], [0.0, tm], [-xm, 0.0], [0.0, -tm], [xm, 0.0]])

    def contains(self, x: ArrayLike, tau: ArrayLike) -> NDArray[np.bool_]:
        """Which (x, tau) samples lie inside (or on) the diamond."""
        xa = np.abs(np.asarray(x, dtype=np.float64))
        ta = np.abs(np.asarray(tau, dtype=np.float64))
        return np.asarray(xa / self.x_max + ta / self.tau_max <= 1.0 + 1e-12)


def velocity_diamond(p: HypoSeaParams, supply_voltage: float) -> Diamond:
    """Joint torque vs rotor velocity limits of a motor on ``supply_voltage`` [V]."""
    if not supply_voltage > 0.0:
        raise ValueError(f'supply_voltage = {supply_voltage} V: must be > 0')
    stall = p.G_je * p.G_er * p.K_T * supply_voltage / p.R_m
    return Diamond(x_max=supply_voltage / p.K_T, tau_max=stall)


def peak_motor_torque(p: HypoSeaParams, supply_voltage: float) -> float:
    """K_T min(V / R_m, i_max) [N m]: the most torque the motor makes at standstill."""
    return p.K_T * min(supply_voltage / p.R_m, p.max_current)


def acceleration_diamond(p: HypoSeaParams, supply_voltage: float) -> Diamond:
    """Joint torque vs rotor acceleration limits (rotor inertia I_r, peak motor torque)."""
    if not supply_voltage > 0.0:
        raise ValueError(f'supply_voltage = {supply_voltage} V: must be > 0')
    tau_peak = peak_motor_torque(p, supply_voltage)
    return Diamond(x_max=tau_peak / p.I_r, tau_max=p.G_je * p.G_er * tau_peak)


def supply_lines(p: HypoSeaParams, supply_voltage: float, omega_r: ArrayLike) -> FloatArray:
    """The two motor lines tau_j(omega_r) [N m], shape (2, N): +V then -V (module doc)."""
    w = np.asarray(omega_r, dtype=np.float64)
    gain = p.G_je * p.G_er * p.K_T / p.R_m
    return np.vstack([gain * (supply_voltage - p.K_T * w), -gain * (supply_voltage + p.K_T * w)])
