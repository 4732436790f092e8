# Overrides for `jimi launch robot source:=sim_udp overrides:=<this file>`: the dry run of the
# Vicon frame calibration (docs/HARDWARE.md, step 4). The emulated Vicon frame is placed away
# from the robot's (yawed, shifted) and the four backboard markers are streamed, so the
# bridge's poses leave the robot's plane until `vicon_bridge/calibrate_frame` finds the frame.
# Keys as in simulator.yaml.
/**/board_emulator:
  ros__parameters:
    backboard_markers: true      # stream backboard_bl/br/tl/tr [false]
    vicon_yaw: 0.35              # backboard edge's yaw about Vicon z [rad] [0.0]
    vicon_origin: [0.8, -0.4, 0.05]  # world origin in the Vicon frame [m] [[0, 0, 0]]
