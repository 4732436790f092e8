# Parameters of the hardware-facing nodes of `jimi launch robot` (source:=sim_udp or hardware).
# ROS 2 parameter file: `/**/<node name>:` matches the node in any namespace; meaning, unit and
# [default] beside each key. The launch passes `boards_file` inline: jimi_driver's boards.yaml
# for hardware, boards_sim.yaml (the emulators on loopback) for sim_udp. Keys a node does not
# declare are ignored by rclpy, so keep these in step with the nodes' ParameterDescriptors.
/**/motor_board_driver:
  ros__parameters:
    autostart: true            # lifecycle node: configure + activate by itself at start [true]
    command_timeout: 0.05      # no ActuatorCommand for this long -> safe (zero) output [s] [0.05]
    discovery_timeout: 2.0     # give up discovering boards after [s] [2.0]
/**/vicon_bridge:
  ros__parameters:
    address: 0.0.0.0           # local address the Vicon UDP stream arrives on [0.0.0.0]
    port: 51001                # UDP port of the stream [51001]
    backboard_tilt: 0.267      # tilt of the planarizing backboard, pi/2 - acos(37/140) (7.2) [rad] [0.267]
    stale_timeout: 0.05        # a body unseen this long is reported missing [s] [0.05]
