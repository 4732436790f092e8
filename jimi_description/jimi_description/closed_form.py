"""Closed-form M, C, g of planar JIMI in the thesis coordinates, derived with sympy.

q = [theta_s, theta_t, theta_b, x_f, y_f] (thesis 3.13-3.24): link angles from the vertical,
thesis CCW positive, and the point foot in the plane. The derivation starts from the
kinematics of Fig 3.1 only (each link's CoM on its joint line, a from the foot-side joint):

    shank CoM = foot + a_s e(theta_s),  knee = foot + (a_s + b_s) e(theta_s)
    thigh CoM = knee + a_t e(theta_t),  hip  = knee + (a_t + b_t) e(theta_t)
    body CoM  = hip + a_b e(theta_b),   e(theta) = (-sin theta, cos theta)

T = sum 1/2 m |p_dot|^2 + 1/2 I theta_dot^2, V = sum m g y; M = d^2 T / dqdot^2, the Coriolis
matrix from the Christoffel symbols, g = dV/dq. This is an independent check of Pinocchio
(SPEC.md: the printed 3.18/3.20 carry transcription errors, so they are not copied). Needs
sympy (requirements/dev.txt): a test and design tool, not a runtime dependency.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import NDArray

from jimi_description.params import RobotParams

FloatArray = NDArray[np.float64]
ClosedForm = tuple[
    Callable[[FloatArray], FloatArray],
    Callable[[FloatArray, FloatArray], FloatArray],
    Callable[[FloatArray], FloatArray],
]


@lru_cache(maxsize=1)
def _symbolic() -> tuple[Any, ...]:
    """Symbolic M(q), C(q, qd) and g(q) with the link parameters as symbols."""
    import sympy as sp

    ths, tht, thb, xf, yf = sp.symbols('theta_s theta_t theta_b x_f y_f')
    dths, dtht, dthb, dxf, dyf = sp.symbols('dtheta_s dtheta_t dtheta_b dx_f dy_f')
    ms, mt, mb, Is, It, Ib = sp.symbols('m_s m_t m_b I_s I_t I_b', positive=True)
    a_s, b_s, a_t, b_t, a_b, grav = sp.symbols('a_s b_s a_t b_t a_b g', positive=True)
    q = sp.Matrix([ths, tht, thb, xf, yf])
    qd = sp.Matrix([dths, dtht, dthb, dxf, dyf])

    def e(th: Any) -> Any:
        return sp.Matrix([-sp.sin(th), sp.cos(th)])

    foot = sp.Matrix([xf, yf])
    p_s = foot + a_s * e(ths)
    knee = foot + (a_s + b_s) * e(ths)
    p_t = knee + a_t * e(tht)
    hip = knee + (a_t + b_t) * e(tht)
    p_b = hip + a_b * e(thb)

    def vel(p: Any) -> Any:
        return p.jacobian(q) * qd

    kinetic = (
        ms * vel(p_s).dot(vel(p_s)) / 2
        + mt * vel(p_t).dot(vel(p_t)) / 2
        + mb * vel(p_b).dot(vel(p_b)) / 2
        + (Is * dths**2 + It * dtht**2 + Ib * dthb**2) / 2
    )
    potential = grav * (ms * p_s[1] + mt * p_t[1] + mb * p_b[1])
    M = sp.simplify(sp.hessian(kinetic, qd))
    n = 5
    C = sp.zeros(n, n)
    for k in range(n):
        for j in range(n):
            C[k, j] = sum(
                (sp.diff(M[k, j], q[i]) + sp.diff(M[k, i], q[j]) - sp.diff(M[i, j], q[k]))
                * qd[i]
                / 2
                for i in range(n)
            )
    g = sp.Matrix([sp.diff(potential, qi) for qi in q])
    params = (ms, mt, mb, Is, It, Ib, a_s, b_s, a_t, b_t, a_b, grav)
    return q, qd, params, M, sp.simplify(C), g


def closed_form(robot: RobotParams) -> ClosedForm:
    """Numeric (M(q), C(q, qd), g(q)) in the thesis coordinates for this robot's links."""
    import sympy as sp

    q, qd, params, M, C, g = _symbolic()
    s, t, b = robot.shank, robot.thigh, robot.body
    numbers = (s.mass, t.mass, b.mass, s.inertia, t.inertia, b.inertia)
    lengths = (s.a, s.b, t.a, t.b, b.a, robot.plane_gravity)
    values = dict(zip(params, (*numbers, *lengths), strict=True))
    M_f = sp.lambdify([q], M.subs(values), 'numpy')
    C_f = sp.lambdify([q, qd], C.subs(values), 'numpy')
    g_f = sp.lambdify([q], g.subs(values), 'numpy')

    def mass(qv: FloatArray) -> FloatArray:
        return np.asarray(M_f(np.asarray(qv, dtype=float)), dtype=float)

    def coriolis(qv: FloatArray, qdv: FloatArray) -> FloatArray:
        return np.asarray(
            C_f(np.asarray(qv, dtype=float), np.asarray(qdv, dtype=float)), dtype=float
        )

    def gravity(qv: FloatArray) -> FloatArray:
        return np.asarray(g_f(np.asarray(qv, dtype=float)), dtype=float).reshape(5)

    return mass, coriolis, gravity
