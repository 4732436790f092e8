# Model-based estimate of one HypoSEA (SPEC.md section 6; thesis 6.33-6.56).
#
# Port-Hamiltonian model: input u = [v_a, tau_ext], state x = [Phi_m, h_r, h_j, theta_e],
# efforts psi = [i_m, thetadot_r, thetadot_j, tau_ee]; dx/dt = (A_R + A_01) psi + B u.

std_msgs/Header header      # stamp: time of the last fused measurement
string name                 # actuator name

uint8 FILTER_EKF = 0
uint8 FILTER_UKF = 1
uint8 filter

float64[4] state            # x: [Phi_m Wb (V s), h_r N m s, h_j N m s, theta_e rad]
float64[16] state_covariance # covariance of x, row-major 4x4, in the units of x squared
float64[4] effort           # psi: [i_m A, thetadot_r rad/s, thetadot_j rad/s, tau_ee N m]
float64[4] effort_variance  # variances of psi (diagonal), units of psi squared

float64 joint_torque          # tau_j = G_je tau_e estimate [N m] (4.19)
float64 joint_torque_variance # [N^2 m^2]

# Model parameters phi (names in the order of the values), e.g. R_m [ohm], L_m [H], K_T [N m/A],
# I_r [kg m^2], I_j [kg m^2], b_r, b_e, b_j [N m s/rad], K_e [N/m], l_p [m].
string[] parameter_names
float64[] parameters
float64[] parameter_std

# Power flows [W]; positive in the direction named. Their balance defines power_unmodelled.
float64 power_electrical      # v_a i_m, delivered by the supply into the motor
float64 power_resistance      # R_m i_m^2, dissipated in the winding
float64 power_inductance      # d/dt (Phi_m^2 / 2 L_m), stored in the inductance
float64 power_electromechanical # K_T i_m thetadot_r, converted electrical -> rotor
float64 power_rotor_kinetic   # d/dt (h_r^2 / 2 I_r)
float64 power_rotor_friction  # b_r thetadot_r^2, dissipated
float64 power_spring          # d/dt V_e(theta_e), stored in the spring
float64 power_differential_friction # b_e thetadot_e^2, dissipated
float64 power_joint_kinetic   # d/dt (h_j^2 / 2 I_j)
float64 power_joint_friction  # b_j thetadot_j^2, dissipated
float64 power_external        # tau_ext thetadot_j, delivered to the load (robot)
float64 power_unmodelled      # residual of the power balance (should be ~0)
float64 energy_unmodelled     # time integral of power_unmodelled since start [J]

uint32 samples_fused          # measurements used since start
uint32 samples_rejected       # NaN/inf, stamps going backwards, out-of-range
uint32 covariance_repairs     # times P was re-symmetrized / made positive definite
uint32 reinitializations      # filter restarts after a long gap
