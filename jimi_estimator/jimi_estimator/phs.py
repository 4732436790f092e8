"""Port-Hamiltonian model of one HypoSEA (thesis 6.33-6.56), v1 and v2.

State, input and efforts (SI units):

    x   = [Phi_m, h_r, h_j, theta_e]   flux [V s], rotor/joint momentum [N m s], deflection [rad]
    u   = [v_a, tau_ext]               applied voltage [V], external (load) joint torque [N m]
    psi = dH/dx = [i_m, thetadot_r, thetadot_j, tau_ee]     [A, rad/s, rad/s, N m]

with Hamiltonian H = Phi_m^2/(2 L_m) + h_r^2/(2 I_r) + h_j^2/(2 I_j) + V_e(theta_e) and

    xdot = (A_R + A_01) psi + B u,     z = B^T psi.

Derivation (bond graph of Fig 6.3), with thetadot_e = thetadot_r / G_er - G_je thetadot_j (6.43)
and tau_e = tau_ee + b_e thetadot_e (6.46):

    Phidot = v_a - R_m i_m - K_T thetadot_r                                           (6.41)
    hdot_r = K_T i_m - b_r thetadot_r - tau_e / G_er                                  (6.48)
    hdot_j = G_je tau_e - b_j thetadot_j - tau_ext                                    (6.52)

Expanding tau_e, the differential friction contributes -b_e c c^T psi with
c = [0, 1/G_er, -G_je, 0]: a symmetric, negative semidefinite block. It belongs in the
dissipative A_R (not in the skew A_01, as the thesis prints it), and the h_r row carries
+b_e G_je / G_er thetadot_j (as in 6.50; the printed 6.51 / 6.55 flip that sign). Hence

    A_R  = -diag(R_m, b_r, b_j, 0) - b_e c c^T          (psi^T A_R psi <= 0)
    A_01 = [[0, -K_T, 0, 0], [K_T, 0, 0, -1/G_er], [0, 0, 0, G_je], [0, 1/G_er, -G_je, 0]]
    B    = [[1, 0], [0, 0], [0, -1], [0, 0]]                                          (6.56)

and the power balance dH/dt = v_a i_m - tau_ext thetadot_j + psi^T A_R psi closes exactly.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from jimi_description.hyposea import spring_energy, spring_stiffness, spring_torque
from jimi_description.params import PHI_NAMES, HypoSeaParams
from jimi_estimator.errors import EstimatorParameterError

FloatArray = NDArray[np.float64]

STATE_NAMES = ('Phi_m', 'h_r', 'h_j', 'theta_e')
EFFORT_NAMES = ('i_m', 'thetadot_r', 'thetadot_j', 'tau_ee')
INPUT_NAMES = ('v_a', 'tau_ext')

B_MATRIX = np.array([[1.0, 0.0], [0.0, 0.0], [0.0, -1.0], [0.0, 0.0]])
"""Input matrix B of (6.56): v_a drives the flux, tau_ext loads the joint."""


@dataclass(frozen=True)
class PowerFlows:
    """Per-component power flows [W], positive in the direction named (HypoSeaEstimate.msg)."""

    electrical: float | FloatArray  # v_a i_m, supply -> motor
    resistance: float | FloatArray  # R_m i_m^2, dissipated
    inductance: float | FloatArray  # d/dt Phi^2/(2 L_m), stored
    electromechanical: float | FloatArray  # K_T i_m thetadot_r, electrical -> rotor
    rotor_kinetic: float | FloatArray  # d/dt h_r^2/(2 I_r), stored
    rotor_friction: float | FloatArray  # b_r thetadot_r^2, dissipated
    spring: float | FloatArray  # d/dt V_e(theta_e), stored
    differential_friction: float | FloatArray  # b_e thetadot_e^2, dissipated
    joint_kinetic: float | FloatArray  # d/dt h_j^2/(2 I_j), stored
    joint_friction: float | FloatArray  # b_j thetadot_j^2, dissipated
    external: float | FloatArray  # tau_ext thetadot_j, delivered to the load

    @property
    def unmodelled(self) -> float | FloatArray:
        """Residual of the whole-actuator balance: supply minus everything modelled [W]."""
        return self.electrical - (
            self.resistance
            + self.inductance
            + self.rotor_kinetic
            + self.rotor_friction
            + self.spring
            + self.differential_friction
            + self.joint_kinetic
            + self.joint_friction
            + self.external
        )


def validate_params(p: HypoSeaParams) -> HypoSeaParams:
    """Refuse parameters the model cannot use (naming parameter, value and range)."""
    positive = ('R_m', 'L_m', 'K_T', 'I_r', 'I_j', 'K_e', 'G_er', 'G_je', 'r')
    for name in positive:
        value = float(getattr(p, name))
        if not (np.isfinite(value) and value > 0.0):
            raise EstimatorParameterError(f'{name} = {value!r} is out of range: allowed (0, inf)')
    for name in ('b_r', 'b_e', 'b_j', 'l_p'):
        value = float(getattr(p, name))
        if not (np.isfinite(value) and value >= 0.0):
            raise EstimatorParameterError(f'{name} = {value!r} is out of range: allowed [0, inf)')
    if p.version not in ('v1', 'v2'):
        raise EstimatorParameterError(f'version = {p.version!r}: allowed v1, v2')
    return p


def with_parameters(p: HypoSeaParams, values: dict[str, float]) -> HypoSeaParams:
    """A copy of p with some of the phi parameters (PHI_NAMES) replaced."""
    unknown = sorted(set(values) - set(PHI_NAMES))
    if unknown:
        raise EstimatorParameterError(f'unknown parameter(s) {unknown}; allowed {list(PHI_NAMES)}')
    changes: dict[str, Any] = {k: float(v) for k, v in values.items()}
    return validate_params(replace(p, **changes))


class HypoSeaModel:
    """The port-Hamiltonian HypoSEA (6.33-6.56) for one parameter set."""

    def __init__(self, params: HypoSeaParams):
        """Build the constant structure matrices from validated parameters."""
        self.p = validate_params(params)
        p = self.p
        c = np.array([0.0, 1.0 / p.G_er, -p.G_je, 0.0])
        self.c_e = c  # thetadot_e = c . psi (6.43)
        self.A_R = -np.diag([p.R_m, p.b_r, p.b_j, 0.0]) - p.b_e * np.outer(c, c)
        self.A_01 = np.array(
            [
                [0.0, -p.K_T, 0.0, 0.0],
                [p.K_T, 0.0, 0.0, -1.0 / p.G_er],
                [0.0, 0.0, 0.0, p.G_je],
                [0.0, 1.0 / p.G_er, -p.G_je, 0.0],
            ]
        )
        self.A = self.A_R + self.A_01
        self.B = B_MATRIX.copy()
        self._inv_diag = np.array([1.0 / p.L_m, 1.0 / p.I_r, 1.0 / p.I_j])

    # --- energies and efforts -------------------------------------------------------------
    def efforts(self, x: FloatArray) -> FloatArray:
        """Efforts psi = dH/dx = [i_m A, thetadot_r rad/s, thetadot_j rad/s, tau_ee N m]."""
        x = np.asarray(x, dtype=float)
        psi = np.empty_like(x)
        psi[..., :3] = x[..., :3] * self._inv_diag
        psi[..., 3] = spring_torque(x[..., 3], self.p)
        return psi

    def state_from_efforts(self, i_m: float, w_r: float, w_j: float, theta_e: float) -> FloatArray:
        """State x from current [A], rotor and joint velocity [rad/s] and deflection [rad]."""
        p = self.p
        return np.array([p.L_m * i_m, p.I_r * w_r, p.I_j * w_j, theta_e])

    def energies(self, x: FloatArray) -> FloatArray:
        """[inductance, rotor kinetic, joint kinetic, spring] energies [J] (last axis)."""
        x = np.asarray(x, dtype=float)
        e = np.empty_like(x)
        e[..., :3] = 0.5 * x[..., :3] ** 2 * self._inv_diag
        e[..., 3] = spring_energy(x[..., 3], self.p)
        return e

    def hamiltonian(self, x: FloatArray) -> float | FloatArray:
        """Total stored energy H(x) [J]."""
        return np.sum(self.energies(x), axis=-1)

    # --- dynamics -------------------------------------------------------------------------
    def derivative(self, x: FloatArray, u: FloatArray) -> FloatArray:
        """State derivative xdot = (A_R + A_01) psi(x) + B u."""
        return self.efforts(x) @ self.A.T + np.asarray(u, dtype=float) @ self.B.T

    def jacobian(self, x: FloatArray) -> FloatArray:
        """Jacobian d xdot / d x = A diag(1/L_m, 1/I_r, 1/I_j, Ktilde(theta_e)) (4x4)."""
        d = np.array(
            [*self._inv_diag, float(spring_stiffness(x[3], self.p))],
        )
        return self.A * d

    def dissipation(self, psi: FloatArray) -> float | FloatArray:
        """psi^T A_R psi [W] (<= 0): minus the power dissipated by R_m, b_r, b_e, b_j."""
        psi = np.asarray(psi, dtype=float)
        return np.einsum('...i,ij,...j->...', psi, self.A_R, psi)

    def elastic_rate(self, psi: FloatArray) -> float | FloatArray:
        """thetadot_e = thetadot_r / G_er - G_je thetadot_j [rad/s] (6.43)."""
        return np.asarray(psi, dtype=float) @ self.c_e

    def joint_torque(self, psi: FloatArray) -> float | FloatArray:
        """tau_j = G_je tau_e = G_je (tau_ee + b_e thetadot_e) [N m] (4.19, 6.46)."""
        psi = np.asarray(psi, dtype=float)
        return self.p.G_je * (psi[..., 3] + self.p.b_e * self.elastic_rate(psi))

    def model_power_flows(self, x: FloatArray, u: FloatArray) -> PowerFlows:
        """Power flows with the storage rates taken from the model itself (exact balance)."""
        psi = self.efforts(x)
        xdot = self.derivative(x, u)
        return self.power_flows(psi, u, psi[..., :4] * xdot)

    def power_flows(
        self,
        psi: FloatArray,
        u: FloatArray,
        storage_rates: FloatArray,
        cov: FloatArray | None = None,
    ) -> PowerFlows:
        """Power flows from efforts psi, input u and storage rates [W].

        storage_rates: d/dt of the energies in state order (inductance, rotor, joint, spring),
        e.g. finite differences of estimated energies.

        cov: optional 5x5 covariance of [psi, tau_ext] (an estimator's posterior). The
        bilinear flows are then posterior expectations, E[a b] = a_hat b_hat + cov(a, b);
        without that term estimation noise biases every quadratic dissipation upward and the
        correlated errors of tau_ext and thetadot_j bias the external power.
        """
        p = self.p
        psi = np.asarray(psi, dtype=float)
        u = np.asarray(u, dtype=float)
        rates = np.asarray(storage_rates, dtype=float)
        i, w_r, w_j = psi[..., 0], psi[..., 1], psi[..., 2]
        w_e = self.elastic_rate(psi)
        c = np.zeros((5, 5)) if cov is None else np.asarray(cov, dtype=float)
        c_e = self.c_e
        var_we = c_e @ c[:4, :4] @ c_e
        return PowerFlows(
            electrical=u[..., 0] * i,
            resistance=p.R_m * (i**2 + c[0, 0]),
            inductance=rates[..., 0],
            electromechanical=p.K_T * (i * w_r + c[0, 1]),
            rotor_kinetic=rates[..., 1],
            rotor_friction=p.b_r * (w_r**2 + c[1, 1]),
            spring=rates[..., 3],
            differential_friction=p.b_e * (w_e**2 + var_we),
            joint_kinetic=rates[..., 2],
            joint_friction=p.b_j * (w_j**2 + c[2, 2]),
            external=u[..., 1] * w_j + c[4, 2],
        )
