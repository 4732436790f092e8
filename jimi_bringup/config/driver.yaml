# Parameters of the hardware-facing nodes of `jimi launch robot` (source:=sim_udp or hardware).
# ROS 2 parameter file: `/**/<node name>:` matches the node in any namespace; meaning, unit and
# [default] beside each key; the names are jimi_driver/node_params.py's DRIVER_PARAMS and
# VICON_PARAMS. The launch passes inline `boards_file` (jimi_driver's boards.yaml for hardware,
# boards_sim.yaml, the emulated boards on loopback, for sim_udp), `robot_description`
# (robot:=) and `use_sim_time`.
/**/motor_board_driver:
  ros__parameters:
    autostart: true            # lifecycle node: configure + activate at start, outputs disarmed [true]
    host_address: 0.0.0.0      # IPv4 the driver binds [0.0.0.0]
    host_port: 47000           # UDP port the driver binds, 0 = any [47000]
    command_timeout: 0.05      # command older than this -> zero duty [s] [0.05]
    silence_timeout: 0.05      # no STATUS for this long -> FAULT_COMMS [s] [0.05]
    configure_timeout: 3.0     # time to discover and open all sessions [s] [3.0]
    codec: jimi_v1             # board wire format: an entry point of jimi_hardware.board_codecs [jimi_v1]
    overvoltage_threshold: 46.0  # bus over-voltage trip, within the 48 V board rating [V] [46.0]
    diagnostics_period: 1.0    # diagnostics publishing period [s] [1.0]
/**/vicon_bridge:
  ros__parameters:
    source: tracker_udp        # tracker_udp | simulator | datastream [tracker_udp]
    address: 0.0.0.0           # UDP bind address (tracker_udp) or Vicon host (datastream) [0.0.0.0]
    port: 51001                # UDP port of the Tracker stream [51001]
    backboard_tilt: 0.26746322824390045  # pi/2 - acos(37/140), thesis 7.2 [rad] [0.26746322824390045]
    stale_timeout: 0.05        # no pose for this long -> stale on diagnostics [s] [0.05]
    diagnostics_period: 1.0    # diagnostics publishing period [s] [1.0]
