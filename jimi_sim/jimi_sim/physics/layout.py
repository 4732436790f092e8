"""The simulator's flat state vector and the per-actuator constants of its hot path.

State vector x (one float array, integrated with fixed-step RK4):
    x[0:5]   q = [x_hip, z_hip, theta_body, hip, knee]       [m, m, rad, rad, rad]
    x[5:10]  v = dq/dt                                      [m/s, rad/s]
    x[10:13] hip HypoSEA:  i_m [A], theta_r [rad], thetadot_r [rad/s]
    x[13:16] knee HypoSEA: i_m [A], theta_r [rad], thetadot_r [rad/s]
    x[16]    bus voltage [V]
    x[17:21] energy accumulators [J]: work in, dissipated, contact work, external work
"""

from __future__ import annotations

from typing import NamedTuple

from jimi_description.params import HypoSeaParams

NX = 21
IQ, IV = slice(0, 5), slice(5, 10)
IACT = (10, 13)  # first index of each actuator block (hip, knee)
IBUS = 16
IW_IN, IW_DISS, IW_CONTACT, IW_EXT = 17, 18, 19, 20


class HyposeaConstants(NamedTuple):
    """One HypoSEA's constants as plain floats (thesis 4.2-4.6), in compiled.py's P_ACT order.

    A tuple, so that `compiled.parameters` copies it into its parameter array as it is.
    """

    G_er: float  # rotor -> hypocycloid (elastic) gear ratio [-]
    G_je: float  # elastic -> joint gear ratio [-]
    K_e2r: float  # K_e * 2 r: spring stiffness times the gear's diameter [N/m * m]
    r2: float  # 2 r: the hypocycloid gear's diameter [m]
    l_p: float  # spring pretension [m]
    b_e: float  # viscous friction across the elastic differential [N m s/rad]
    dry: float  # Coulomb friction on the rotor [N m]
    R_m: float  # winding resistance [ohm]
    K_T: float  # torque constant = back-EMF constant [N m/A]
    L_m: float  # winding inductance [H]
    b_r: float  # rotor viscous friction [N m s/rad]
    I_r: float  # rotor inertia [kg m^2]

    @classmethod
    def of(cls, a: HypoSeaParams) -> HyposeaConstants:
        """The constants of actuator parameters `a`."""
        return cls(
            a.G_er,
            a.G_je,
            a.K_e * 2.0 * a.r,
            2.0 * a.r,
            a.l_p,
            a.b_e,
            a.dry_friction,
            a.R_m,
            a.K_T,
            a.L_m,
            a.b_r,
            a.I_r,
        )
