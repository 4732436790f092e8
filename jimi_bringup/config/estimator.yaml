# Parameters of the estimators of `jimi launch robot` (identical for every source:=).
# ROS 2 parameter file: `/**/<node name>:` matches the node in any namespace; meaning, unit and
# [default] beside each key; the names are those the jimi_estimator nodes declare. The launch
# passes inline `robot` (robot:=), `params_file` (params:=, a `jimi sysid` actuator YAML) and
# `use_sim_time`; `overrides:=FILE` comes after this file.
/**/hyposea_estimator:
  ros__parameters:
    filter: ekf                # ekf | ukf: the HypoSEA observer of chapter 6 [ekf]
    backend: compiled          # EKF implementation: compiled (numba) | filterpy (reference) [compiled]
    track_resistance: true     # track R_m online (forgetting, chapter 6 item 5) [true]
    current_std: 0.05          # motor current sensor noise [A] [0.05]
    tau_ext_rate_std: 1000.0   # random walk of the external torque [N m/sqrt(s)] [1000.0]
    max_gap: 0.05              # a longer gap between samples re-initializes the filter [s] [0.05]
    tracker_time_constant: 10.0  # forgetting time constant of R_m tracking [s] [10.0]
/**/robot_state_estimator:
  ros__parameters:
    joint_source: joint_states # joint angles from joint_states [joint_states]
    backend: compiled          # rigid-body and EKF evaluation: compiled | pinocchio (reference) [compiled]
    rate: 500.0                # robot_state publication rate [Hz] [500.0]
    pose_timeout: 0.03         # a body pose older than this is stale [s] [0.03]
    joints_timeout: 0.02       # joint angles older than this are stale [s] [0.02]
    switch_time_constant: 0.1  # decay of the body-switch offset [s] [0.1]
    base_model: momentum       # momentum: EKF on base pose + centroidal momentum, foot fixed in stance | kinematic: CV filter per base coordinate [momentum]
    position_std: 0.0005       # Vicon position noise [m] [0.0005]
    angle_std: 0.002           # Vicon angle noise [rad] [0.002]
    accel_std: 2.0             # kinematic model only: base white-acceleration noise [m/s^2, rad/s^2] [2.0]
    contact_height: 0.002      # touchdown: foot height below this [m] [0.002]
    contact_speed: 0.3         # touchdown: the foot does not rise faster than this [m/s] [0.3]
    touchdown_speed: 0.1       # touchdown: the foot comes down faster than this, or pushes [m/s] [0.1]
    liftoff_height: 0.008      # lift-off without joint torques: Vicon foot height above this [m] [0.008]
    liftoff_force: 1.0         # lift-off: contact force implied by the joint_states effort below this [N] [1.0]
    contact_force: 20.0        # ... once it was above this in the stance (it carried the robot) [N] [20.0]
    contact_samples: 2         # consecutive joint samples that confirm a contact change [-] [2]
    min_flight: 0.02           # no touchdown this soon after a lift-off, unless the foot is below -liftoff_height [s] [0.02]
    momentum_std: 0.5          # flight model error of the centroidal momentum [N, N m] [0.5]
    grf_std: 300.0             # stance: the unknown ground force as white noise [N] [300.0]
    impulse_std: 5.0           # touchdown impulse through the foot [N s] [5.0]
    foot_speed_std: 0.01       # stance: zero foot velocity pseudo-measurement [m/s] [0.01]
    pose_std: 0.02             # base pose random walk beside the momentum [m/sqrt(s), rad/sqrt(s)] [0.02]
    external_force_std: 20.0   # random walk of a force besides the foot's (a hand, a stand) [N/sqrt(s)] [20.0]
    joint_accel_std: 10.0      # joint rates from a Kalman filter of the encoder angles, not their difference (0 = joint_states rates) [rad/s^2/sqrt(Hz)] [10.0]
