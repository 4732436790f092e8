# Record profile 'sysid': everything the actuator / robot system identification needs
# (SPEC.md sections 5-6: HypoSEA spring, motor and friction models; thesis chapter 8).
# Used as: jimi bag record -o DIR --profile sysid
#
# topics: glob patterns on topic names without the leading '/' ('*' matches any characters,
#         '/' included); the recorder re-scans the graph, so topics that appear later are
#         recorded from the moment they appear.
description: actuator state/command/estimate, joint states, robot state, Vicon poses, ground truth, diagnostics
topics:
  - actuators/*/state       # jimi_msgs/ActuatorState, 1 kHz per actuator (sensor data QoS)
  - actuators/*/command     # jimi_msgs/ActuatorCommand (sensor data QoS)
  - actuators/*/estimate    # jimi_msgs/HypoSeaEstimate (sensor data QoS)
  - joint_states            # sensor_msgs/JointState: rad, rad/s, N m
  - robot_state             # jimi_msgs/RobotState
  - vicon/*/pose            # geometry_msgs/PoseStamped per body: the robot identification's base
  - simulator/ground_truth/*  # simulator truth: RobotState, energies, contact events
  - diagnostics             # diagnostic_msgs/DiagnosticArray, ~1 Hz per node
