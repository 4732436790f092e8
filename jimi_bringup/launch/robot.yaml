# JIMI, the whole graph: `jimi launch robot [source:=sim_udp|sim|hardware] [arg:=value ...]`.
# `jimi launch robot --show-args` lists the arguments; `--dry-run` prints every process and its
# command line without starting anything. Topic names follow CONTRIBUTING.md's topic graph.
#
#   source:=sim_udp   board_emulator (one simulation behind emulated motor boards on loopback
#                     UDP, streaming the Vicon Tracker frames of the same simulation) + the
#                     real motor_board_driver and vicon_bridge (protocol-level swap). Real
#                     time on the wall clock (no /clock), or with lockstep:=true the board
#                     emulator keeps sim time on /clock and every node follows it.
#   source:=sim       simulator publishing /clock and the driver's and the bridge's topics
#                     itself (topic-level swap): no driver, no bridge, no UDP. Sim time.
#   source:=hardware  motor_board_driver + vicon_bridge against the boards of
#                     jimi_hardware/config/boards.yaml and the stream of config/driver.yaml.
# Estimators and controllers (estimation_control.yaml) are identical for the three sources.
description: JIMI robot graph (simulated over UDP, simulated topics, or hardware)
arguments:
  source:
    default: sim_udp
    choices: [sim_udp, sim, hardware]
    description: where sensor data comes from and commands go (see the header of robot.yaml)
  robot:
    default: $(select $(eq $(var source) hardware) as_built design)
    description: >-
      jimi_description robot for every node (design = Table 3.1, as_built = chapter 8, or a
      robot YAML path); default design in simulation, as_built on hardware
  params:
    default: ''
    description: >-
      `jimi sysid` actuator YAML: the HypoSEA estimator uses the identified parameters
      ('' = those of robot:=)
  overrides:
    default: ''
    description: >-
      extra ROS 2 parameter file passed to every node after the shipped config/*.yaml, so its
      values win ('' = none)
  namespace:
    default: ''
    description: namespace of the whole robot graph ('' = the root)
  lockstep:
    default: 'false'
    choices: ['true', 'false']
    description: >-
      simulated sources: the simulator (source:=sim) or the board emulator (source:=sim_udp,
      through the real driver) waits, after every step, until the torque controllers, the
      centroidal controller and the state estimator have answered it (jimi_sim/lockstep.py),
      so the closed loop over DDS is the same on any machine; sim time then runs at what the
      graph allows (at most real time), published on /clock
  use_sim_time:
    default: $(or $(eq $(var source) sim) $(and $(eq $(var source) sim_udp) $(var lockstep)))
    choices: ['true', 'false']
    description: >-
      nodes take time from /clock (default true where there is one: source:=sim, and
      source:=sim_udp with lockstep:=true)
  compose:
    default: 'true'
    choices: ['true', 'false']
    description: >-
      run the hardware-side graph (driver, Vicon bridge, estimators, controllers) in ONE
      process, container jimi_robot, whose nodes hand their 1 kHz topics to each other
      in-process (jimi_common/intra_process.py; DDS only for outside subscribers, and a
      recorder takes them in batches on /jimi_robot/telemetry); false: a process per node
  calibration_file:
    default: $(select $(eq $(var source) hardware) ~/.ros/jimi_calibration.yaml ~/.ros/jimi_sim_udp_calibration.yaml)
    description: >-
      the driver's encoder calibration YAML (written by its ~/calibrate); under
      source:=sim_udp the board emulator writes its emulated encoders' calibration there
      first (a file of its own, so a hardware calibration is never overwritten)
  boards_file:
    default: $(find-pkg-share jimi_hardware)/config/$(select $(eq $(var source) hardware) boards.yaml boards_sim.yaml)
    description: motor board table of the driver (and of the board emulator under sim_udp)
  record:
    default: 'false'
    choices: ['true', 'false']
    description: record a bag (jimi bag record) while the robot runs
  record_profile:
    default: all
    description: record profile of jimi_bringup/config/record_profiles (all, sysid, ...)
  bag:
    default: runs/robot/$(now)
    description: bag folder when record:=true (must not exist yet)
  ground_truth:
    default: 'false'
    choices: ['true', 'false']
    description: >-
      source:=sim only: the simulator publishes robot_state (its ground truth) and
      robot_state_estimator is not started (control without estimation errors)
  arm:
    default: 'false'
    choices: ['true', 'false']
    description: >-
      arm the centroidal controller once it is up (it starts disarmed; never armed by
      default, on hardware arm it by hand: jimi service call /centroidal_controller/arm ...)
  foxglove:
    default: 'false'
    choices: ['true', 'false']
    description: start a Foxglove WebSocket live view (needs the foxglove-sdk package)
  foxglove_port:
    default: '8765'
    description: TCP port of the Foxglove WebSocket server
  tf:
    default: 'false'
    choices: ['true', 'false']
    description: >-
      publish robot_description, /tf_static and /tf of the estimated state (what
      robot_state_publisher gives RViz), /tf at 50 Hz at most
actions:
  # The recorder starts first, so it sees every topic appear, and stops last.
  - process:
      name: recorder
      if: $(var record)
      package: jimi_bringup
      executable: jimi
      cmd: [bag, record, --profile, $(var record_profile), -o, $(var bag),
            '$(select $(var use_sim_time) --use-sim-time)']
      sigint_timeout: 10.0
      required: true             # record:=true asked for the data: no recorder, no run
  - group:
      namespace: $(var namespace)
      actions:
        # --- simulation -------------------------------------------------------------------
        - node:
            if: $(eq $(var source) sim)
            package: jimi_sim
            executable: simulator
            name: simulator
            plugin: jimi_sim.simulator_node:SimulatorNode
            required: true
            parameters:
              - $(find-pkg-share jimi_bringup)/config/simulator.yaml
              - $(var overrides)
              - use_sim_time: false              # the simulator is the clock
                robot: $(var robot)
                ground_truth_state: $(var ground_truth)
                start_paused: $(var arm)         # arm_robot un-pauses it once armed
                lockstep: $(var lockstep)
        - node:
            if: $(eq $(var source) sim_udp)
            package: jimi_sim
            executable: board_emulator
            name: board_emulator
            plugin: jimi_sim.board_emulator_node:BoardEmulatorNode
            required: true
            parameters:
              - $(find-pkg-share jimi_bringup)/config/simulator.yaml
              - $(var overrides)
              - use_sim_time: false              # free-running: wall time; lockstep: the clock
                robot: $(var robot)
                boards_file: $(var boards_file)
                calibration_file: $(var calibration_file)
                lockstep: $(var lockstep)
                start_paused: $(var arm)         # frozen until armed: arm_robot un-pauses it
        # --- driver and Vicon bridge (real for sim_udp and hardware), composed with the
        # estimators and controllers of estimation_control.yaml (same container name) -------
        - container:
            name: jimi_robot
            compose: $(var compose)
            # real time: the torque loops answer each board sample first, the estimators and
            # the controller run after them on the newest sample; lockstep waits for them all
            lanes: $(not $(var lockstep))
            required: true
            sigint_timeout: 5.0
            nodes:
            - node:
                unless: $(eq $(var source) sim)
                package: jimi_driver
                executable: motor_board_driver
                name: motor_board_driver
                plugin: jimi_driver.motor_board_driver:MotorBoardDriver
                required: true             # no driver: no safe state for the boards -> stop all
                sigint_timeout: 3.0
                parameters:
                  - $(find-pkg-share jimi_bringup)/config/driver.yaml
                  - $(var overrides)
                  - use_sim_time: $(var use_sim_time)
                    robot_description: $(var robot)
                    boards_file: $(var boards_file)
                    calibration_file: $(var calibration_file)
                    # The emulated boards start with the driver (and take seconds to build their
                    # model on a loaded machine): give discovery longer than on hardware.
                    configure_timeout: $(select $(eq $(var source) sim_udp) 30.0 3.0)
                    # Lockstep: the board clock is sim time, and the boards are silent while the
                    # emulator is paused or waits for the graph (up to lockstep_timeout).
                    stamp_board_time: $(and $(eq $(var source) sim_udp) $(var lockstep))
                    # Each command goes out as the torque loop answers (the composed fast path),
                    # not one period later; lockstep waits for the COMMAND naming its STATUS.
                    command_push: true
                    silence_timeout: $(select $(and $(eq $(var source) sim_udp) $(var lockstep)) 10.0 0.05)
                    resession_timeout: $(select $(and $(eq $(var source) sim_udp) $(var lockstep)) 60.0 1.0)
            - node:
                unless: $(eq $(var source) sim)
                package: jimi_driver
                executable: vicon_bridge
                name: vicon_bridge
                plugin: jimi_driver.vicon_bridge:ViconBridge
                respawn: true              # alone: stateless, a restart loses nothing
                respawn_delay: 1.0
                parameters:
                  - $(find-pkg-share jimi_bringup)/config/driver.yaml
                  - $(var overrides)
                  - use_sim_time: $(var use_sim_time)
                    # lockstep: the emulated Vicon's frames are 1 / vicon_rate (simulator.yaml) apart
                    # in sim time from 0 s: stamped from their frame number, exactly
                    stamp_frame_period: $(select $(and $(eq $(var source) sim_udp) $(var lockstep)) 0.002 0.0)
        # --- estimation and control: the same for every source -----------------------------
        - include:
            file: $(dirname)/estimation_control.yaml
            arguments:
              state_estimator: $(not $(and $(eq $(var source) sim) $(var ground_truth)))
  # Live view (optional): a Foxglove WebSocket server bridging a few topics.
  - node:
      if: $(var foxglove)
      package: jimi_bringup
      executable: foxglove_bridge
      name: foxglove_bridge
      namespace: $(var namespace)
      parameters:
        - port: $(var foxglove_port)
          use_sim_time: $(var use_sim_time)
          robot: $(var robot)
  # RViz (optional): the URDF and the frames of robot_state, by ROS convention.
  - node:
      if: $(var tf)
      package: jimi_bringup
      executable: robot_tf_publisher
      name: robot_tf_publisher
      namespace: $(var namespace)
      parameters:
        - robot: $(var robot)
          use_sim_time: $(var use_sim_time)
  # Arming (optional, one-shot): the controller starts disarmed and is armed through ~/arm
  # (under source:=sim_udp the driver's boards too); in simulation (sim, sim_udp) the robot
  # waits frozen until then (it does not fall while the other nodes start) and is un-paused
  # right after.
  - node:
      if: $(var arm)
      package: jimi_bringup
      executable: arm_robot
      name: arm_robot
      namespace: $(var namespace)
      parameters:
        - unpause_simulator: $(not $(eq $(var source) hardware))
          simulator: $(select $(eq $(var source) sim) simulator board_emulator)
          arm_driver: $(eq $(var source) sim_udp)    # the real driver: arm its boards too
          timeout: 60.0
          # every estimator and controller is up (each publishes one of these)
          ready_topics: [robot_state, joint_torque_command, actuators/hip/estimate, actuators/hip/command]
          recorder_node: $(select $(var record) jimi_bag_recorder)   # the bag from the first step
