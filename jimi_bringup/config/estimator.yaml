# Parameters of the estimators of `jimi launch robot` (identical for every source:=).
# ROS 2 parameter file: `/**/<node name>:` matches the node in any namespace; meaning, unit and
# [default] beside each key. `params:=FILE` (e.g. from `jimi sysid`) is passed after this file
# and overrides it. Keys a node does not declare are ignored by rclpy, so keep these in step
# with the nodes' ParameterDescriptors.
/**/hyposea_estimator:
  ros__parameters:
    filter: ekf                # ekf | ukf: the HypoSEA observer of chapter 6 [ekf]
    robot: as_built            # robot description giving the actuator parameters [as_built]
    rate_hz: 1000.0            # estimate publication rate (one per ActuatorState) [Hz] [1000.0]
/**/robot_state_estimator:
  ros__parameters:
    robot: as_built            # robot description: link masses, lengths [as_built]
    rate_hz: 1000.0            # RobotState publication rate [Hz] [1000.0]
    vicon_timeout: 0.05        # Vicon older than this: state from joints + last body [s] [0.05]
