# Record profile 'vicon': what the Vicon latency estimate needs (docs/HARDWARE.md, step 4).
# Used as: jimi bag record -o DIR --profile vicon, then jimi vicon latency DIR
#
# topics: glob patterns on topic names without the leading '/' (see sysid.yaml).
description: encoder joint angles, Vicon body poses and diagnostics (Vicon latency)
topics:
  - joint_states            # sensor_msgs/JointState: encoder joint angles [rad], 1 kHz
  - vicon/*/pose            # geometry_msgs/PoseStamped per body (sensor data QoS)
  - diagnostics             # diagnostic_msgs/DiagnosticArray: the bridge's latency_s
