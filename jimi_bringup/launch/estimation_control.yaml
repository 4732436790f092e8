# Estimation and control of JIMI, identical for every source (included by robot.yaml; can be
# launched alone against a running simulator or driver: `jimi launch estimation_control`).
# compose:=true runs the four nodes in ONE process on a MultiThreadedExecutor (container
# `jimi_core`), the Python counterpart of ROS composition: each node module exposes its Node
# class (`plugin:`), which takes **kwargs for rclpy.node.Node (the container passes cli_args).
description: JIMI estimators and controllers (HypoSEA observers, robot state, centroidal + torque control)
arguments:
  params:
    default: ''
    description: extra ROS 2 parameter file passed after the shipped ones ('' = none)
  use_sim_time:
    default: 'true'
    choices: ['true', 'false']
    description: nodes take time from /clock
  compose:
    default: 'false'
    choices: ['true', 'false']
    description: run the four nodes in one process (MultiThreadedExecutor)
actions:
  - container:
      name: jimi_core
      compose: $(var compose)
      required: true
      nodes:
        - node:
            package: jimi_estimator
            executable: hyposea_estimator
            name: hyposea_estimator
            plugin: jimi_estimator.hyposea_estimator_node:HyposeaEstimatorNode
            required: true
            parameters:
              - $(find-pkg-share jimi_bringup)/config/estimator.yaml
              - $(var params)
              - use_sim_time: $(var use_sim_time)
        - node:
            package: jimi_estimator
            executable: robot_state_estimator
            name: robot_state_estimator
            plugin: jimi_estimator.robot_state_estimator_node:RobotStateEstimatorNode
            required: true
            parameters:
              - $(find-pkg-share jimi_bringup)/config/estimator.yaml
              - $(var params)
              - use_sim_time: $(var use_sim_time)
        - node:
            package: jimi_control
            executable: centroidal_controller
            name: centroidal_controller
            plugin: jimi_control.centroidal_controller_node:CentroidalControllerNode
            required: true             # a dead controller means a falling robot: stop all
            parameters:
              - $(find-pkg-share jimi_bringup)/config/controller.yaml
              - $(var params)
              - use_sim_time: $(var use_sim_time)
        - node:
            package: jimi_control
            executable: hyposea_torque_controller
            name: hyposea_torque_controller
            plugin: jimi_control.hyposea_torque_controller_node:HyposeaTorqueControllerNode
            required: true
            parameters:
              - $(find-pkg-share jimi_bringup)/config/controller.yaml
              - $(var params)
              - use_sim_time: $(var use_sim_time)
