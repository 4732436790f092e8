# JIMI robot description: the DESIGN links of thesis Table 3.1 (section 3.4.8) with the prototype
# HypoSEA-v1 actuators (Table 4.1, section 4.3) instead of the v2: for simulator studies of the
# v1 transmission (G_je = 10/7, the "design mistake" found at calibration). Not a built robot. Units: SI. Loaded by jimi_sim,
# jimi_control and jimi_estimator through jimi_description.params.load_robot('design').
robot:
  name: design_v1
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

# HypoSEA-v1 at hip and knee: Table 4.1 where the thesis gives the value, v2 magnitudes otherwise.
actuators:
  hip: &hypsea_v1
    version: v1
    G_er: 12.8333333333    # elasticity-rotor reduction [-] (Table 4.1: 12.83; = G_jr / G_je = 18.33 / (10/7))
    G_je: 1.4285714286     # joint-elasticity reduction 10/7 [-] (Table 4.1, 4.23)
    R_m: 2.64              # winding resistance [ohm] (Table 4.1)
    L_m: 2.76e-3           # winding inductance [H] (Table 4.1)
    K_T: 0.30              # torque constant [N m/A] (Table 4.1)
    I_r: 1.2e-4            # rotor inertia [kg m^2] (same motor as v2; estimate)
    I_j: 5.0e-3            # output-side inertia [kg m^2] (estimate)
    b_r: 2.0e-4            # rotor viscous friction [N m s/rad] (estimate)
    b_e: 0.02              # differential viscous friction [N m s/rad] (estimate)
    b_j: 0.08              # joint viscous friction [N m s/rad] (Table 3.1 joint damping)
    K_e: 10090.0           # spring stiffness [N/m] (Table 4.1: 10.09 N/mm)
    l_p: 0.040             # pretension [m] (Table 4.1 max pretension 40 mm)
    r: 0.024               # hypocycloid gear radius [m] (Table 4.1)
    encoder_counts: 8192   # counts/rev (Table 4.1)
    supply_voltage: 42.0   # nominal bus [V]
    max_voltage: 48.0      # board limit [V] (v1 verified 71 N m at 48 V, 4.6.2)
    max_current: 20.0      # motor current limit [A]
    max_deflection: 1.9    # usable |theta_e| [rad] (same hypocycloid geometry as v2)
    dry_friction: 0.0      # Coulomb rotor friction [N m]
  knee: *hypsea_v1
