# Parameters of the robot_state_estimator node (jimi_estimator/robot_state_estimator_node.py).
# Read-only; re-validated by robot_state.StateConfig (errors name parameter, value, range).
robot_state_estimator:
  ros__parameters:
    robot: as_built               # jimi_description robot (name or YAML path)
    joint_source: joint_states    # joint_states | actuators (then it publishes joint_states)
    rate: 500.0                   # robot_state publication rate [Hz]
    pose_timeout: 0.03            # a Vicon body pose older than this is stale [s]
    joints_timeout: 0.02          # joint angles older than this are stale [s]
    switch_time_constant: 0.1     # decay of the offset kept when the source body changes [s]
    accel_std: 2.0                # base white-acceleration noise of the velocity filter [m/s^2]
