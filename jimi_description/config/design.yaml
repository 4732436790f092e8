# JIMI robot description: the DESIGN parameters of thesis Table 3.1 (section 3.4.8), with
# HypoSEA-v2 actuators (Table 4.1, section 4.7-4.8). Units: SI. Loaded by jimi_sim,
# jimi_control and jimi_estimator through jimi_description.params.load_robot('design').
robot:
  name: design
  gravity: 9.81            # [m/s^2], vertical
  plane_tilt: 0.0          # [rad] backboard tilt theta_B: a vertical plane, as simulated in the thesis
  links:
    # a: CoM distance from the foot-side joint [m]; b: CoM distance to the head-side joint [m]
    shank: {mass: 0.8, inertia: 0.078, a: 0.21, b: 0.14}   # Table 3.1: m_s, I_s, a_s, b_s
    thigh: {mass: 2.5, inertia: 0.06, a: 0.18, b: 0.17}    # Table 3.1: m_t, I_t, a_t, b_t
    body:  {mass: 7.4, inertia: 0.23, a: 0.19, b: 0.30}    # Table 3.1: m_b, I_b, a_b; b: drawn length only
  ground:
    friction: 0.8          # foot Coulomb friction mu [-] (Table 3.1)
    stiffness: 10000.0     # soft ground K_GP [N/m] (3.30)
    damping: 1000.0        # soft ground K_GD [N s/m] (3.31)

# HypoSEA-v2 at hip and knee. Table 4.1 values where the thesis gives them; the rest are
# magnitudes consistent with section 4.8 (identify them: `jimi sysid`).
actuators:
  hip: &hypsea_v2
    version: v2
    G_er: 17.0             # rotor -> hypocycloid gear ratio (4.19, v2)
    G_je: 1.0              # hypocycloid -> joint ratio (v2; v1 was 10/7)
    R_m: 2.64              # winding resistance [ohm] (Table 4.1)
    L_m: 2.76e-3           # winding inductance [H] (Table 4.1; tau_e = L/R = 1.04 ms)
    K_T: 0.30              # torque constant [N m/A] = back-EMF constant [V s/rad] (Table 4.1)
    I_r: 1.2e-4            # rotor inertia [kg m^2] (4.8.1: reflected 17^2 x 1.2e-4 = 0.0347)
    I_j: 5.0e-3            # output-side inertia of the actuator [kg m^2] (estimate)
    b_r: 2.0e-4            # rotor viscous friction [N m s/rad] (estimate)
    b_e: 0.02              # differential viscous friction [N m s/rad] (estimate)
    b_j: 0.08              # joint viscous friction [N m s/rad] (Table 3.1 joint damping)
    K_e: 39000.0           # spring stiffness [N/m]: incremental stiffness 2 K_e l_p r = 75 N m/rad (4.8.1)
    l_p: 0.040             # pretension [m] (Table 4.1 max pretension 40 mm)
    r: 0.024               # hypocycloid gear radius [m] (Table 4.1)
    encoder_counts: 8192   # counts/rev, rotor and hypocycloid encoders (Table 4.1)
    supply_voltage: 42.0   # nominal battery bus [V]
    max_voltage: 48.0      # motor boards are limited to 48 V (SPEC.md section 5)
    max_current: 20.0      # motor current limit [A] (6 N m rotor torque -> ~100 N m joint)
    max_deflection: 1.9    # usable |theta_e| [rad]: ~2.0 in 4.2.4; the curve (4.4) stops rising at 1.97 here
    dry_friction: 0.0      # Coulomb rotor friction [N m] (off by default)
  knee: *hypsea_v2
