# Overrides for `jimi launch robot source:=sim overrides:=<this file>`: the simulator's joints are
# ideal torque sources (jimi_sim actuators: ideal) and the torque controllers hand the desired
# joint torque to the simulated boards (output: joint_torque, the boards' own torque loop), so
# the centroidal controller is tested without the HypoSEA's torque-tracking limits (with
# HypoSEAs use hyposea_gait.yaml: the 10 cm thesis gait exceeds the motors' speed limit;
# docs/CONTROL.md).
# `jimi demo` runs its DDS part with it. Keys as in simulator.yaml and controller.yaml.
/**/simulator:
  ros__parameters:
    actuators: ideal           # ideal (torque sources) | hyposea [hyposea]
    initial_state: drop        # 5 cm above the ground, the controller's acceptance start [standing]
/**/hyposea_torque_controller:
  ros__parameters:
    output: joint_torque       # MODE_JOINT_TORQUE: the board applies the torque itself [voltage]
/**/centroidal_controller:
  ros__parameters:
    # lockstep:=true makes the simulator wait for the controller, so a wall-clock deadline on
    # the QP only throws good solutions away on a loaded machine (late -> safe torque) [0.0008]
    qp_time_limit: 0.1
