# Parameters of the simulation side of `jimi launch robot` (source:=sim_udp or source:=sim).
# ROS 2 parameter file: `/**/<node name>:` matches the node in any namespace. Each key has its
# meaning, unit and [default] beside it. The launch passes, after this file: `params:=FILE`
# (e.g. identified by `jimi sysid`), then inline values that depend on `source:=`
# (`use_sim_time`, the simulator's `interface` topics|udp). Keys a node does not declare are
# ignored by rclpy, so keep these in step with the nodes' ParameterDescriptors.
/**/simulator:
  ros__parameters:
    robot: as_built            # robot description: design (Table 3.1) | as_built (chapter 8) [as_built]
    initial_state: standing    # named initial state of jimi_sim/config/initial_states.yaml [standing]
    dt: 0.001                  # integration step [s] [0.001] (thesis 3.4.2 used 0.002)
    real_time_factor: 1.0      # simulated s per wall s; 0 = as fast as possible [1.0]
    publish_ground_truth: true # publish simulator/ground_truth/* (robot state, energies) [true]
/**/board_emulator:
  ros__parameters:
    # The emulated boards listen where jimi_driver/config/boards_sim.yaml says (127.0.0.1,
    # UDP ports 47011 hip, 47012 knee); the launch passes that file as `boards_file`.
    status_rate_hz: 1000       # STATUS packets per second per board [Hz] [1000] (4.7)
    packet_loss: 0.0           # probability of dropping a STATUS packet [-] [0.0]
/**/vicon_emulator:
  ros__parameters:
    address: 127.0.0.1         # where the Vicon UDP stream is sent [127.0.0.1]
    port: 51001                # UDP port of the stream (vicon_bridge listens there) [51001]
    rate_hz: 500.0             # frames per second (the lab's cameras, 8.1) [Hz] [500.0]
    latency: 0.0               # added delay of every frame [s] [0.0] (the lab saw 5-10 ms spikes)
