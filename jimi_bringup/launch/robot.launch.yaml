# JIMI robot graph (simulated over UDP, simulated topics, or hardware)
#
# `jimi launch robot [source:=sim_udp|sim|hardware] [arg:=value ...]`; on a full ROS 2 install
# also `ros2 launch jimi_bringup robot.launch.yaml ...` (a process per node there: composition
# is the suite launcher's, docs/launch.md). `jimi launch robot --show-args` lists the
# arguments; `--dry-run` prints every process and its command line without starting anything.
# Topic names follow CONTRIBUTING.md's topic graph.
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
# Estimators and controllers (estimation_control.launch.yaml) are the same for every source.
launch:
  - arg:
      name: source
      default: sim_udp
      choice: [{value: sim_udp}, {value: sim}, {value: hardware}]
      description: where sensor data comes from and commands go (see the header of this file)
  - arg:
      name: part
      default: all
      choice: [{value: all}, {value: robot}, {value: devices}]
      description: >-
        source:=sim_udp across hosts: all (one host), robot (driver, Vicon bridge, estimators,
        controllers, arming: the robot's computer), devices (the board emulator alone: the
        lab's boards and Vicon PC; its boards_file addresses and vicon_host point across the
        network); docs/launch.md, "Across hosts"
  - arg:
      name: controller
      default: centroidal
      choice: [{value: centroidal}, {value: exciter}]
      description: >-
        centroidal (hopping) or exciter (sysid_exciter's guarded multisine, for
        identification with the robot in its harness; in simulation with
        config/overrides/harness_excitation.yaml); docs/HARDWARE.md
  - arg:
      name: robot
      default: $(if $(equals $(var source) hardware) as_built design)
      description: >-
        jimi_description robot for every node (design = Table 3.1, as_built = chapter 8, or a
        robot YAML path); default design in simulation, as_built on hardware
  - arg:
      name: params
      default: ''
      description: >-
        `jimi sysid` actuator YAML: every node that uses actuator parameters (driver, HypoSEA
        estimator, centroidal controller, torque loops) merges it over robot:='s ('' = none)
  - arg:
      name: overrides
      default: $(find-pkg-share jimi_bringup)/config/overrides/none.yaml
      description: >-
        extra ROS 2 parameter file given to every node after the shipped config/*.yaml, so its
        values win (the default sets nothing)
  - arg:
      name: namespace
      default: ''
      description: namespace of the whole robot graph ('' = the root)
  - arg:
      name: lockstep
      default: 'false'
      choice: [{value: 'true'}, {value: 'false'}]
      description: >-
        simulated sources: the simulator (source:=sim) or the board emulator (source:=sim_udp,
        through the real driver) waits, after every step, until the torque controllers, the
        centroidal controller and the state estimator have answered it (jimi_sim/lockstep.py),
        so the closed loop over DDS is the same on any machine; sim time then runs at what the
        graph allows (at most real time), published on /clock
  - arg:
      name: use_sim_time
      default: $(or $(equals $(var source) sim) $(and $(equals $(var source) sim_udp) $(var lockstep)))
      choice: [{value: 'true'}, {value: 'false'}]
      description: >-
        nodes take time from /clock (default true where there is one: source:=sim, and
        source:=sim_udp with lockstep:=true)
  - arg:
      name: compose
      default: 'true'
      choice: [{value: 'true'}, {value: 'false'}]
      description: >-
        run the hardware-side graph (driver, Vicon bridge, estimators, controllers) in ONE
        process, container jimi_robot, whose nodes hand their 1 kHz topics to each other
        in-process (jimi_common/intra_process.py; DDS only for outside subscribers, and a
        recorder takes them in batches on /jimi_robot/telemetry); false: a process per node
  - arg:
      name: realtime
      default: 'true'
      choice: [{value: 'true'}, {value: 'false'}]
      description: >-
        run the board emulator (SCHED_FIFO 60), the hardware-side graph (50) and the
        simulator (40) under the real-time scheduler, so the 1 kHz chain preempts the
        recorder, plots and anything else on the machine; where the system refuses, each
        process says so and runs normally. Not under lockstep:=true, where the simulation
        runs as fast as the graph allows and would hold both cores (docs/launch.md,
        "Real-time scheduling")
  - arg:
      name: calibration_file
      default: $(if $(equals $(var source) hardware) ~/.ros/jimi_calibration.yaml ~/.ros/jimi_sim_udp_calibration.yaml)
      description: >-
        the driver's encoder calibration YAML (written by its ~/calibrate); under
        source:=sim_udp the board emulator writes its emulated encoders' calibration there
        first (a file of its own, so a hardware calibration is never overwritten)
  - arg:
      name: boards_file
      default: $(find-pkg-share jimi_hardware)/config/$(if $(equals $(var source) hardware) boards.yaml boards_sim.yaml)
      description: motor board table of the driver (and of the board emulator under sim_udp)
  - arg:
      name: vicon_latency
      default: $(if $(equals $(var source) sim_udp) 0.0075 0.0)
      description: >-
        capture-to-receipt latency of the Vicon stream [s], which the Tracker UDP stream does
        not carry: vicon_bridge stamps each pose at receipt minus this. Default: the board
        emulator's mean (vicon_latency_min/max, 5-10 ms) under sim_udp, 0 on hardware until
        measured (docs/HARDWARE.md); lockstep stamps the emulated frames exactly instead
  - arg:
      name: vicon_calibration_file
      default: $(if $(equals $(var source) hardware) ~/.ros/jimi_vicon_calibration.yaml '')
      description: >-
        vicon_bridge's frame and latency calibration YAML (written by its ~/calibrate_frame
        and by jimi vicon latency --write): read at start when it exists, and then its values
        win over backboard_tilt, yaw, origin and vicon_latency; '' = none (default under
        simulation, where the emulated frame is the configured one)
  - arg:
      name: record
      default: 'false'
      choice: [{value: 'true'}, {value: 'false'}]
      description: record a bag (jimi bag record) while the robot runs
  - arg:
      name: record_profile
      default: all
      description: record profile of jimi_bringup/config/record_profiles (all, sysid, ...)
  - arg:
      name: bag
      default: runs/robot/$(eval "time.strftime('%Y%m%d-%H%M%S')" time)
      description: bag folder when record:=true (must not exist yet)
  - arg:
      name: ground_truth
      default: 'false'
      choice: [{value: 'true'}, {value: 'false'}]
      description: >-
        source:=sim only: the simulator publishes robot_state (its ground truth) and
        robot_state_estimator is not started (control without estimation errors)
  - arg:
      name: arm
      default: 'false'
      choice: [{value: 'true'}, {value: 'false'}]
      description: >-
        arm the centroidal controller once it is up (it starts disarmed; never armed by
        default, on hardware arm it by hand: jimi service call /centroidal_controller/arm ...)
  - arg:
      name: foxglove
      default: 'false'
      choice: [{value: 'true'}, {value: 'false'}]
      description: start a Foxglove WebSocket live view (needs the foxglove-sdk package)
  - arg:
      name: foxglove_port
      default: '8765'
      description: TCP port of the Foxglove WebSocket server
  - arg:
      name: tf
      default: 'false'
      choice: [{value: 'true'}, {value: 'false'}]
      description: >-
        publish robot_description, /tf_static and /tf of the estimated state (what
        robot_state_publisher gives RViz), /tf at 50 Hz at most
  # The recorder starts first, so it sees every topic appear, and stops last.
  - executable:
      if: $(var record)
      name: recorder
      cmd: >-
        $(exec-in-pkg jimi jimi_bringup) bag record --profile $(var record_profile)
        -o $(var bag) --use-sim-time=$(var use_sim_time)
      sigterm_timeout: 10.0
      on_exit: shutdown          # record:=true asked for the data: no recorder, no run
      env:                       # real time: below the graph, above the simulator
        - name: JIMI_REALTIME_PRIORITY
          value: "$(if $(and $(var realtime) $(not $(var lockstep))) 45 0)"
  - group:
      children:
        - push-ros-namespace: {namespace: $(var namespace)}
        # --- simulation -----------------------------------------------------------------
        # the simulator is the clock (sim time): below the graph, which it then never delays
        - let: {name: jimi_realtime_priority, value: "$(if $(and $(var realtime) $(not $(var lockstep))) 40 0)"}
        - node:
            if: $(equals $(var source) sim)
            pkg: jimi_sim
            exec: simulator
            name: simulator
            on_exit: shutdown
            param:
              - from: $(find-pkg-share jimi_bringup)/config/simulator.yaml
              - from: $(var overrides)
              - {name: use_sim_time, value: false}     # the simulator is the clock
              - {name: robot, value: $(var robot)}
              - {name: ground_truth_state, value: $(var ground_truth)}
              - {name: start_paused, value: $(var arm)} # arm_robot un-pauses it once armed
              - {name: lockstep, value: $(var lockstep)}
        # the emulated boards stand for hardware with its own clock: above the graph
        - let: {name: jimi_realtime_priority, value: "$(if $(and $(var realtime) $(not $(var lockstep))) 60 0)"}
        - node:
            if: $(and $(equals $(var source) sim_udp) $(not $(equals $(var part) robot)))
            pkg: jimi_sim
            exec: board_emulator
            name: board_emulator
            on_exit: shutdown
            param:
              - from: $(find-pkg-share jimi_bringup)/config/simulator.yaml
              - from: $(var overrides)
              - {name: use_sim_time, value: false}     # free-running: wall time; lockstep: the clock
              - {name: robot, value: $(var robot)}
              - {name: boards_file, value: $(var boards_file)}
              - {name: calibration_file, value: $(var calibration_file)}
              - {name: lockstep, value: $(var lockstep)}
              - {name: start_paused, value: $(var arm)} # frozen until armed: arm_robot un-pauses it
        # --- driver and Vicon bridge (real for sim_udp and hardware), composed with the
        # estimators and controllers of estimation_control.launch.yaml (same container) -----
        - let: {name: jimi_container, value: "$(if $(var compose) jimi_robot)"}
        - let: {name: jimi_realtime_priority, value: "$(if $(and $(var realtime) $(not $(var lockstep))) 50 0)"}
        # real time: the torque loops answer each board sample first, the estimators and the
        # controller run after them on the newest sample; lockstep waits for them all
        - let: {name: jimi_container_lanes, value: "$(not $(var lockstep))"}
        - node:
            if: $(and $(not $(equals $(var source) sim)) $(not $(equals $(var part) devices)))
            pkg: jimi_driver
            exec: motor_board_driver
            name: motor_board_driver
            on_exit: shutdown          # no driver: no safe state for the boards -> stop all
            sigterm_timeout: 3.0
            param:
              - from: $(find-pkg-share jimi_bringup)/config/driver.yaml
              - from: $(var overrides)
              - {name: use_sim_time, value: $(var use_sim_time)}
              - {name: robot_description, value: $(var robot)}
              - {name: params_file, value: $(var params)}
              - {name: boards_file, value: $(var boards_file)}
              - {name: calibration_file, value: $(var calibration_file)}
              # The emulated boards start with the driver (and take seconds to build their
              # model on a loaded machine): give discovery longer than on hardware.
              - name: configure_timeout
                value: $(if $(equals $(var source) sim_udp) 30.0 3.0)
              # Lockstep: the board clock is sim time, and the boards are silent while the
              # emulator is paused or waits for the graph (up to lockstep_timeout).
              - name: stamp_board_time
                value: $(and $(equals $(var source) sim_udp) $(var lockstep))
              # Each command goes out as the torque loop answers (the composed fast path),
              # not one period later; lockstep waits for the COMMAND naming its STATUS.
              - {name: command_push, value: true}
              - name: silence_timeout
                value: $(if $(and $(equals $(var source) sim_udp) $(var lockstep)) 10.0 0.05)
              - name: resession_timeout
                value: $(if $(and $(equals $(var source) sim_udp) $(var lockstep)) 60.0 1.0)
        - node:
            if: $(and $(not $(equals $(var source) sim)) $(not $(equals $(var part) devices)))
            pkg: jimi_driver
            exec: vicon_bridge
            name: vicon_bridge
            respawn: 'true'            # alone: stateless, a restart loses nothing
            respawn_delay: 1.0
            param:
              - from: $(find-pkg-share jimi_bringup)/config/driver.yaml
              - from: $(var overrides)
              - {name: use_sim_time, value: $(var use_sim_time)}
              # lockstep: the emulated Vicon's frames are 1 / vicon_rate (simulator.yaml)
              # apart in sim time from 0 s: stamped from their frame number, exactly
              - name: stamp_frame_period
                value: $(if $(and $(equals $(var source) sim_udp) $(var lockstep)) 0.002 0.0)
              - {name: latency, value: $(var vicon_latency)}
              - {name: calibration_file, value: $(var vicon_calibration_file)}
        # --- estimation and control: the same for every source ---------------------------
        - include:
            unless: $(equals $(var part) devices)
            file: $(dirname)/estimation_control.launch.yaml
            arg:
              - name: state_estimator
                value: $(not $(and $(equals $(var source) sim) $(var ground_truth)))
  # Live view (optional): a Foxglove WebSocket server bridging a few topics.
  - node:
      if: $(var foxglove)
      pkg: jimi_bringup
      exec: foxglove_bridge
      name: foxglove_bridge
      namespace: $(var namespace)
      param:
        - {name: port, value: $(var foxglove_port)}
        - {name: use_sim_time, value: $(var use_sim_time)}
        - {name: robot, value: $(var robot)}
  # RViz (optional): the URDF and the frames of robot_state, by ROS convention.
  - node:
      if: $(var tf)
      pkg: jimi_bringup
      exec: robot_tf_publisher
      name: robot_tf_publisher
      namespace: $(var namespace)
      param:
        - {name: robot, value: $(var robot)}
        - {name: use_sim_time, value: $(var use_sim_time)}
  # Arming (optional, one-shot): the controller starts disarmed and is armed through ~/arm
  # (under source:=sim_udp the driver's boards too); in simulation (sim, sim_udp) the robot
  # waits frozen until then (it does not fall while the other nodes start) and is un-paused
  # right after.
  - node:
      if: $(and $(var arm) $(not $(equals $(var part) devices)))
      pkg: jimi_bringup
      exec: arm_robot
      name: arm_robot
      namespace: $(var namespace)
      param:
        - {name: unpause_simulator, value: $(not $(equals $(var source) hardware))}
        - name: simulator
          value: $(if $(equals $(var source) sim) simulator board_emulator)
        - {name: arm_driver, value: $(equals $(var source) sim_udp)} # the real driver: arm its boards too
        - {name: arm_controller, value: $(equals $(var controller) centroidal)}
        - {name: timeout, value: 60.0}
        # every estimator and controller is up (each publishes one of these)
        - name: ready_topics
          value: [robot_state, joint_torque_command, actuators/hip/estimate, actuators/hip/command]
        - {name: recorder_node, value: $(if $(var record) jimi_bag_recorder)} # the bag from the first step
