# Parameters of the controllers of `jimi launch robot` (identical for every source:=).
# ROS 2 parameter file: `/**/<node name>:` matches the node in any namespace; meaning, unit and
# [default] beside each key. The centroidal gains are thesis Table 5.1 (the names are
# jimi_control/gains.py's PARAMETERS table, which declares them with their ranges).
/**/centroidal_controller:
  ros__parameters:
    rate_hz: 1000.0            # control loop rate [Hz] [1000.0]
    stance_time: 0.2           # T_Sd, desired stance time [s] [0.2]
    flight_time: 0.25          # T_Fd, desired flight time [s] [0.25]
    K_cP: 50.0                 # centroidal angle gain of (5.9) [N m/rad] [50.0]
    K_cD: 25.0                 # centroidal angular momentum gain of (5.9) [1/s] [25.0]
    K_R: 3800.0                # virtual rocket spring stiffness (5.8) [N/m] [3800.0]
    h_R: 0.1                   # rocket rise per stance (5.7) [m] [0.1]
    K_lP: 300.0                # flight leg length P gain [1/s^2] [300.0]
    K_lD: 30.0                 # flight leg length D gain [1/s] [30.0]
    K_thlP: 300.0              # flight leg angle P gain [1/s^2] [300.0]
    K_thlD: 30.0               # flight leg angle D gain [1/s] [30.0]
/**/hyposea_torque_controller:
  ros__parameters:
    rate_hz: 1000.0            # command rate (one ActuatorCommand per state) [Hz] [1000.0]
    rotor_kp: 20.0             # rotor angle P gain of (4.26) [N m/rad] [20.0]
    rotor_kd: 0.2              # rotor velocity D gain of (4.26) [N m s/rad] [0.2]
