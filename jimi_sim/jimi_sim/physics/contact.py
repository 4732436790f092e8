"""Rigid point-contact maps of the foot (thesis 3.34-3.43), pure functions of (q, v)."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from jimi_sim.physics.types import FloatArray


def foot_jacobian(q: FloatArray, shank_length: float, thigh_length: float) -> FloatArray:
    """d(x_f, z_f)/dv of the point foot in model coordinates (2x5) [m/m, m/rad]."""
    tt = q[2] + q[3]
    ts = tt + q[4]
    jx_s, jz_s = shank_length * math.cos(ts), shank_length * math.sin(ts)
    jx_t, jz_t = thigh_length * math.cos(tt), thigh_length * math.sin(tt)
    return np.array(
        [
            [1.0, 0.0, jx_s + jx_t, jx_s + jx_t, jx_s],
            [0.0, 1.0, jz_s + jz_t, jz_s + jz_t, jz_s],
        ]
    )


def impact_map(
    model: pin.Model, data: pin.Data, q: FloatArray, v: FloatArray, J: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Perfectly inelastic, non-slipping impact (3.43): (v+, impulse on the foot [N s]).

    v+ = v- + M^-1 J^T Lambda with Lambda = -(J M^-1 J^T)^-1 J v-, so J v+ = 0. This is the
    M-metric projection of v- onto the constraint: the kinetic energy cannot increase.
    """
    Minv = pin.computeMinverse(model, data, q)
    MJt = Minv @ J.T
    impulse = -np.linalg.solve(J @ MJt, J @ v)
    return v + MJt @ impulse, impulse


def sliding_impact_map(
    model: pin.Model,
    data: pin.Data,
    q: FloatArray,
    v: FloatArray,
    J: FloatArray,
    mu: float,
    direction: float,
) -> tuple[FloatArray, FloatArray]:
    """Impact that stops only the normal foot velocity, with the impulse on the cone edge.

    Lambda = Lambda_z [-mu direction, 1] (Coulomb sliding towards `direction` = +-1).
    """
    Minv = pin.computeMinverse(model, data, q)
    d = np.array([-mu * direction, 1.0])
    col = Minv @ (J.T @ d)
    lz = -float(J[1] @ v) / float(J[1] @ col)
    return v + col * lz, d * lz
