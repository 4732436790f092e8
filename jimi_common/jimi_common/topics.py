"""The topic names of the graph contract (CONTRIBUTING.md, "The topic graph"), one place.

Names are relative (resolved in the node's namespace) except `/clock`, `/tf`, `/tf_static`.
A node and the tools that read its output take the name from here, so a rename is one edit.
"""

from __future__ import annotations

JOINT_STATES = 'joint_states'  # sensor_msgs/JointState (hip, knee)
ROBOT_STATE = 'robot_state'  # jimi_msgs/RobotState
JOINT_TORQUE_COMMAND = 'joint_torque_command'  # jimi_msgs/JointTorqueCommand
CONTROLLER_STATUS = 'controller/status'  # jimi_msgs/ControllerStatus
CMD_VEL = 'cmd_vel'  # geometry_msgs/Twist, linear.x forward speed [m/s]
APEX_HEIGHT = 'apex_height'  # std_msgs/Float64, commanded apex height above stance [m]
ESTOP = 'estop'  # std_msgs/Bool, latched
DIAGNOSTICS = 'diagnostics'  # diagnostic_msgs/DiagnosticArray
CLOCK = '/clock'  # rosgraph_msgs/Clock
ROBOT_DESCRIPTION = 'robot_description'  # std_msgs/String, latched URDF
TF, TF_STATIC = '/tf', '/tf_static'  # tf2_msgs/TFMessage
TRUTH_STATE = '~/ground_truth/robot_state'  # the simulator's ground truth (private names)
TRUTH_ENERGY = '~/ground_truth/energy'
TRUTH_EVENTS = '~/ground_truth/contact_events'


def actuator_state(name: str) -> str:
    """jimi_msgs/ActuatorState of one actuator ('hip', 'knee')."""
    return f'actuators/{name}/state'


def actuator_command(name: str) -> str:
    """jimi_msgs/ActuatorCommand of one actuator."""
    return f'actuators/{name}/command'


def actuator_estimate(name: str) -> str:
    """jimi_msgs/HypoSeaEstimate of one actuator."""
    return f'actuators/{name}/estimate'


def vicon_pose(body: str) -> str:
    """geometry_msgs/PoseStamped of one Vicon body ('body', 'thigh', 'shank')."""
    return f'vicon/{body}/pose'
