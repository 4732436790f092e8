# Parameters of the simulation side of `jimi launch robot` (source:=sim or source:=sim_udp).
# ROS 2 parameter file: `/**/<node name>:` matches the node in any namespace. Each key has its
# meaning, unit and [default] beside it; the names are jimi_sim/settings.py's PARAMETERS (and
# board_emulator_node.py's), which declare them with their ranges. The launch passes, after this
# file, `overrides:=FILE`, then inline: `robot` (robot:=), `use_sim_time`, `boards_file`.
/**/simulator:
  ros__parameters:
    initial_state: standing    # named initial state of jimi_sim/config/initial_states.yaml [standing]
    dt: 0.001                  # integration step [s] [0.001] (thesis 3.4.2 used 0.002)
    real_time_factor: 1.0      # simulated s per wall s [-] [1.0]
    contact: rigid             # rigid (3.34-3.43) | soft (K_GP, K_GD of 3.30-3.31) [rigid]
    actuators: hyposea         # hyposea (simulated HypoSEAs, chapter 4) | ideal (torque sources) [hyposea]
    sensors: true              # encoder quantization, current noise, Vicon noise/latency [true]
    ground_truth_state: false  # also publish robot_state (robot_state_estimator does) [false]
    seed: 0                    # random seed of the sensor models [-] [0]
/**/board_emulator:
  ros__parameters:
    initial_state: standing    # named initial state of jimi_sim/config/initial_states.yaml [standing]
    bind_address: 127.0.0.1    # address the emulated boards bind (ports: boards_file) [127.0.0.1]
    codec: jimi_v1             # the emulated boards' wire format (the driver's codec) [jimi_v1]
    status_loss: 0.0           # STATUS packet loss probability per board [-] [0.0]
    vicon: true                # also stream the Vicon Tracker UDP frames of the same simulation [true]
    vicon_host: 127.0.0.1      # Vicon stream destination host (vicon_bridge) [127.0.0.1]
    vicon_port: 51001          # Vicon stream destination UDP port [51001]
    truth_rate: 100.0          # board_emulator/ground_truth/robot_state rate [Hz] [100.0]
