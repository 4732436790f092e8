# JIMI as built (thesis chapter 8): 10.9 kg with battery and laptop, 120 cm tall.
# Link values are scaled from Table 3.1 to the built mass (the thesis does not tabulate them):
# the extra 0.2 kg (10.9 - 10.7 kg) of battery + laptop sits on the body. Identify before use.
robot:
  name: as_built
  gravity: 9.81            # [m/s^2], vertical
  # theta_B = pi/2 - acos(37/140): the backboard, an isosceles triangle 74 cm at the base and
  # 140 cm on the sides, leans back by this much (7.2); the robot's plane sees g cos(theta_B)
  plane_tilt: 0.2675       # [rad]
  links:
    shank: {mass: 0.8, inertia: 0.078, a: 0.21, b: 0.14}   # [kg, kg m^2, m, m]
    thigh: {mass: 2.5, inertia: 0.06, a: 0.18, b: 0.17}
    body:  {mass: 7.6, inertia: 0.25, a: 0.20, b: 0.30}    # 7.4 kg + battery/laptop share
  ground:
    friction: 0.8          # [-]
    stiffness: 10000.0     # [N/m]
    damping: 1000.0        # [N s/m]

actuators:
  hip: &hypsea_v2
    version: v2
    G_er: 17.0             # [-]
    G_je: 1.0              # [-]
    R_m: 2.64              # [ohm]
    L_m: 2.76e-3           # [H]
    K_T: 0.30              # [N m/A]
    I_r: 1.2e-4            # [kg m^2]
    I_j: 5.0e-3            # [kg m^2]
    b_r: 2.0e-4            # [N m s/rad]
    b_e: 0.02              # [N m s/rad]
    b_j: 0.08              # [N m s/rad]
    K_e: 39000.0           # [N/m]
    l_p: 0.040             # [m]
    r: 0.024               # [m]
    encoder_counts: 8192   # [counts/rev]
    supply_voltage: 42.0   # [V]
    max_voltage: 48.0      # [V]
    max_current: 20.0      # [A]
    max_deflection: 1.9    # [rad]
    dry_friction: 0.0      # [N m]
  knee: *hypsea_v2
