# Parameters of the controllers of `jimi launch robot` (identical for every source:=).
# ROS 2 parameter file: `/**/<node name>:` matches the node in any namespace; meaning, unit and
# [default] beside each key. The centroidal gains are thesis Table 5.1 (names and ranges from
# jimi_control/gains.py's PARAMETERS; jimi_control/config/*.yaml lists every parameter). The
# launch passes inline `robot` (robot:=) and `use_sim_time`; `overrides:=FILE` comes after.
/**/centroidal_controller:
  ros__parameters:
    rate: 1000.0               # control loop rate [Hz] [1000.0]
    backend: compiled          # rigid-body evaluation: compiled (numba) | pinocchio (reference) [compiled]
    stance_time: 0.2           # T_Sd, desired stance time (Table 5.1) [s] [0.2]
    flight_time: 0.25          # T_Fd, desired flight time (Table 5.1) [s] [0.25]
    K_cP: 50.0                 # centroidal angle gain of (5.9) [N m/rad] [50.0]
    K_cD: 25.0                 # centroidal angular momentum gain of (5.9) [1/s] [25.0]
    K_R: 3800.0                # virtual rocket spring stiffness (5.8) [N/m] [3800.0]
    K_lP: 300.0                # flight leg length P gain [1/s^2] [300.0]
    K_lD: 30.0                 # flight leg length D gain [1/s] [30.0]
    K_thlP: 300.0              # flight leg angle P gain [1/s^2] [300.0]
    K_thlD: 30.0               # flight leg angle D gain [1/s] [30.0]
    apex_height: 0.1           # commanded apex CoM height above stance until apex_height arrives [m] [0.1]
/**/hyposea_torque_controller:
  ros__parameters:
    output: voltage            # voltage (4.28) | duty (4.29) in ActuatorCommand [voltage]
    derivative: error          # K_D on the deflection error rate (4.26) | measurement (no setpoint kick) [error]
    K_P: 20.0                  # rotor torque per deflection error (4.26) [N m/rad] [20.0]
    K_D: 0.3                   # rotor torque per deflection rate error (4.26) [N m s/rad] [0.3]
    max_duty: 0.95             # |duty| limit [-] [0.95]
    timeout: 0.02              # older torque command or state -> output disabled [s] [0.02]
    min_rate: 500.0            # states handled less often -> output disabled, 0 = off [Hz] [500.0]
