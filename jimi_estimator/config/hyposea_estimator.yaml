# Parameters of the hyposea_estimator node (jimi_estimator/hyposea_estimator_node.py).
# Every value is read-only (structural); the core re-validates them (FilterConfig) and refuses
# a bad value naming it, its value and the allowed range.
hyposea_estimator:
  ros__parameters:
    actuators: [hip, knee]      # actuators to estimate: subscribes actuators/<name>/state
    robot: as_built             # jimi_description robot (name or YAML path): prior parameters
    params_file: ''             # `jimi sysid` YAML merged over the robot's actuators ('' = none)
    filter: ekf                 # ekf | ukf (the UKF costs ~4x the CPU, same accuracy here)
    track_resistance: true      # track R_m online (recursive WLS, forgetting) and feed it back
    tracker_time_constant: 10.0 # forgetting time constant of the R_m tracking [s]
    current_std: 0.05           # motor current sensor noise [A]
    tau_ext_rate_std: 1000.0    # random walk of the external joint torque [N m / sqrt(s)]
    max_gap: 0.05               # a longer gap between samples re-initializes the filter [s]
    load_inertia: 0.0           # joint-side link inertia added to I_j [kg m^2]
