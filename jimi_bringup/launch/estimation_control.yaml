# Estimation and control of JIMI, identical for every source (included by robot.yaml; can be
# launched alone against a running simulator or driver: `jimi launch estimation_control`).
# compose:=true (default) runs the four nodes in ONE process (container `jimi_robot`, which
# robot.yaml also gives the driver and the Vicon bridge), the Python counterpart of ROS
# composition with intra-process communication: each node module exposes its Node class
# (`plugin:`), which takes **kwargs for rclpy.node.Node (the container passes cli_args).
description: JIMI estimators and controllers (HypoSEA observers, robot state, centroidal + torque control)
arguments:
  robot:
    default: design
    description: jimi_description robot (design, as_built or a robot YAML path)
  params:
    default: ''
    description: "`jimi sysid` actuator YAML for the HypoSEA estimator ('' = robot:='s)"
  overrides:
    default: ''
    description: extra ROS 2 parameter file passed after the shipped ones ('' = none)
  use_sim_time:
    default: 'false'
    choices: ['true', 'false']
    description: nodes take time from /clock (true with source:=sim)
  lockstep:
    default: 'false'
    choices: ['true', 'false']
    description: >-
      the simulation waits for the graph (robot.yaml's lockstep:=): the controller then keeps
      its 1 kHz timer, whose steps the lockstep gate waits for
  state_estimator:
    default: 'true'
    choices: ['true', 'false']
    description: start robot_state_estimator (false when the simulator publishes robot_state)
  compose:
    default: 'true'
    choices: ['true', 'false']
    description: >-
      run the four nodes in ONE process (container jimi_robot, intra-process topics; robot.yaml
      adds the driver and the Vicon bridge to it); false: a process per node
actions:
  - container:
      name: jimi_robot
      compose: $(var compose)
      required: true
      nodes:
        - node:
            package: jimi_estimator
            executable: hyposea_estimator
            name: hyposea_estimator
            plugin: jimi_estimator.hyposea_estimator_node:HypoSeaEstimatorNode
            required: true
            parameters:
              - $(find-pkg-share jimi_bringup)/config/estimator.yaml
              - $(var overrides)
              - use_sim_time: $(var use_sim_time)
                robot: $(var robot)
                params_file: $(file $(var params))
        - node:
            package: jimi_estimator
            executable: robot_state_estimator
            name: robot_state_estimator
            plugin: jimi_estimator.robot_state_estimator_node:RobotStateEstimatorNode
            if: $(var state_estimator)
            # Respawned, not required: while it is gone the controller goes to safe mode on
            # the stale state (state_timeout) and waits to be re-armed.
            respawn: true
            respawn_delay: 1.0
            parameters:
              - $(find-pkg-share jimi_bringup)/config/estimator.yaml
              - $(var overrides)
              - use_sim_time: $(var use_sim_time)
                robot: $(var robot)
        - node:
            package: jimi_control
            executable: centroidal_controller
            name: centroidal_controller
            plugin: jimi_control.centroidal_controller_node:CentroidalControllerNode
            required: true             # a dead controller means a falling robot: stop all
            parameters:
              - $(find-pkg-share jimi_bringup)/config/controller.yaml
              - $(var overrides)
              - use_sim_time: $(var use_sim_time)
                robot: $(var robot)
                # composed in real time: a step at each robot_state (500 Hz, estimator.yaml
                # rate), in the thread that estimated it, instead of a 1 kHz timer of its own
                trigger: $(select $(and $(var compose) $(not $(var lockstep))) state timer)
                rate: $(select $(and $(var compose) $(not $(var lockstep))) 500.0 1000.0)
        - node:
            package: jimi_control
            executable: hyposea_torque_controller
            name: hyposea_torque_controller
            plugin: jimi_control.hyposea_torque_controller_node:HypoSeaTorqueControllerNode
            required: true
            parameters:
              - $(find-pkg-share jimi_bringup)/config/controller.yaml
              - $(var overrides)
              - use_sim_time: $(var use_sim_time)
                robot: $(var robot)
