# Parameters of the estimators of `jimi launch robot` (identical for every source:=).
# ROS 2 parameter file: `/**/<node name>:` matches the node in any namespace; meaning, unit and
# [default] beside each key; the names are those the jimi_estimator nodes declare. The launch
# passes inline `robot` (robot:=), `params_file` (params:=, a `jimi sysid` actuator YAML) and
# `use_sim_time`; `overrides:=FILE` comes after this file.
/**/hyposea_estimator:
  ros__parameters:
    filter: ekf                # ekf | ukf: the HypoSEA observer of chapter 6 [ekf]
    track_resistance: true     # track R_m online (forgetting, chapter 6 item 5) [true]
    current_std: 0.05          # motor current sensor noise [A] [0.05]
    tau_ext_rate_std: 1000.0   # random walk of the external torque [N m/sqrt(s)] [1000.0]
    max_gap: 0.05              # a longer gap between samples re-initializes the filter [s] [0.05]
    tracker_time_constant: 10.0  # forgetting time constant of R_m tracking [s] [10.0]
/**/robot_state_estimator:
  ros__parameters:
    joint_source: joint_states # joint angles from joint_states [joint_states]
    rate: 500.0                # robot_state publication rate [Hz] [500.0]
    pose_timeout: 0.03         # a body pose older than this is stale [s] [0.03]
    joints_timeout: 0.02       # joint angles older than this are stale [s] [0.02]
    switch_time_constant: 0.1  # decay of the body-switch offset [s] [0.1]
