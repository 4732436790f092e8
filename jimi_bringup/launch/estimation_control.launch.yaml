# JIMI estimators and controllers (HypoSEA observers, robot state, centroidal + torque control)
#
# Identical for every source; included by robot.launch.yaml, or run alone against a running
# simulator or driver: `jimi launch estimation_control` (`ros2 launch jimi_bringup
# estimation_control.launch.yaml` on a full ROS 2 install).
#
# compose:=true (the default) runs the four nodes in ONE process, the container `jimi_robot`
# (robot.launch.yaml adds the driver and the Vicon bridge to it), with intra-process topics:
# the `jimi_container` launch configuration names the container of the nodes after it
# (docs/launch.md, "Composition"). `ros2 launch` ignores it and runs a process per node.
launch:
  - arg:
      name: robot
      default: design
      description: jimi_description robot (design, as_built or a robot YAML path)
  - arg:
      name: params
      default: ''
      description: >-
        `jimi sysid` actuator YAML merged over robot:='s actuators by every node that uses
        them (HypoSEA estimator, centroidal controller, torque loops; '' = robot:='s)
  - arg:
      name: controller
      default: centroidal
      choice: [{value: centroidal}, {value: exciter}]
      description: >-
        what commands the joint torques: centroidal (the hopping controller) or exciter
        (sysid_exciter: the guarded multisine for identification, robot in its harness)
  - arg:
      name: overrides
      default: $(find-pkg-share jimi_bringup)/config/overrides/none.yaml
      description: extra ROS 2 parameter file given to every node after the shipped ones
  - arg:
      name: use_sim_time
      default: 'false'
      choice: [{value: 'true'}, {value: 'false'}]
      description: nodes take time from /clock (true with source:=sim)
  - arg:
      name: lockstep
      default: 'false'
      choice: [{value: 'true'}, {value: 'false'}]
      description: >-
        the simulation waits for the graph (robot.launch.yaml's lockstep:=): the controller
        then keeps its 1 kHz timer, whose steps the lockstep gate waits for
  - arg:
      name: state_estimator
      default: 'true'
      choice: [{value: 'true'}, {value: 'false'}]
      description: start robot_state_estimator (false when the simulator publishes robot_state)
  - arg:
      name: compose
      default: 'true'
      choice: [{value: 'true'}, {value: 'false'}]
      description: >-
        run the four nodes in ONE process (container jimi_robot, intra-process topics;
        robot.launch.yaml adds the driver and the Vicon bridge to it); false: a process per node
  - group:
      children:
        - let: {name: jimi_container, value: "$(if $(var compose) jimi_robot)"}
        # real time: the torque loops answer each board sample first, the estimators and the
        # controller run after them on the newest sample; lockstep waits for them all
        - let: {name: jimi_container_lanes, value: "$(not $(var lockstep))"}
        - node:
            pkg: jimi_estimator
            exec: hyposea_estimator
            name: hyposea_estimator
            on_exit: shutdown
            param:
              - from: $(find-pkg-share jimi_bringup)/config/estimator.yaml
              - from: $(var overrides)
              - {name: use_sim_time, value: $(var use_sim_time)}
              - {name: robot, value: $(var robot)}
              - {name: params_file, value: $(var params)}
        - node:
            pkg: jimi_estimator
            exec: robot_state_estimator
            name: robot_state_estimator
            if: $(var state_estimator)
            # Respawned, not required (in its own process, compose:=false): while it is gone
            # the controller is in safe mode on the stale state (state_timeout).
            respawn: 'true'
            respawn_delay: 1.0
            param:
              - from: $(find-pkg-share jimi_bringup)/config/estimator.yaml
              - from: $(var overrides)
              - {name: use_sim_time, value: $(var use_sim_time)}
              - {name: robot, value: $(var robot)}
              - {name: params_file, value: $(var params)}
        - node:
            if: $(equals $(var controller) exciter)
            pkg: jimi_control
            exec: sysid_exciter
            name: sysid_exciter
            param:
              - from: $(var overrides)
              - {name: use_sim_time, value: $(var use_sim_time)}
        - node:
            if: $(equals $(var controller) centroidal)
            pkg: jimi_control
            exec: centroidal_controller
            name: centroidal_controller
            on_exit: shutdown            # a dead controller means a falling robot: stop all
            param:
              - from: $(find-pkg-share jimi_bringup)/config/controller.yaml
              - from: $(var overrides)
              - {name: use_sim_time, value: $(var use_sim_time)}
              - {name: robot, value: $(var robot)}
              - {name: params_file, value: $(var params)}
              # composed in real time: a step at each robot_state (500 Hz, estimator.yaml
              # rate), in the thread that estimated it, instead of a 1 kHz timer of its own
              - name: trigger
                value: $(if $(and $(var compose) $(not $(var lockstep))) state timer)
              - name: rate
                value: $(if $(and $(var compose) $(not $(var lockstep))) 500.0 1000.0)
        - node:
            pkg: jimi_control
            exec: hyposea_torque_controller
            name: hyposea_torque_controller
            on_exit: shutdown
            param:
              - from: $(find-pkg-share jimi_bringup)/config/controller.yaml
              - from: $(var overrides)
              - {name: use_sim_time, value: $(var use_sim_time)}
              - {name: robot, value: $(var robot)}
              - {name: params_file, value: $(var params)}
