# Overrides for `jimi launch robot source:=sim|sim_udp controller:=exciter arm:=true
# overrides:=<this file> record:=true record_profile:=sysid`: identification in the bring-up
# harness (docs/HARDWARE.md). The simulated robot hangs in the harness, its foot clear of the
# ground, and sysid_exciter drives both joints through the torque loops.
/**/simulator:
  ros__parameters:
    harness: true              # hang the robot where it is reset [false]
    initial_state: hung        # the standing posture, foot 0.15 m clear [standing]
/**/board_emulator:
  ros__parameters:
    harness: true
    initial_state: hung
/**/sysid_exciter:
  ros__parameters:
    duration: 30.0             # [s] [30.0]
    # peak joint torque hip, knee [N m] [[20, 20]]: the hip's spring must deflect past ~0.4 rad
    # for `jimi sysid` to tell K_e from K_e l_p (the spring's cubic term)
    amplitude: [35.0, 20.0]
    joint_min: [-1.0, -0.2]    # excited range, hip, knee [rad] [[-1.0, -0.2]]
    joint_max: [1.0, 2.2]      # [rad] [[1.0, 2.2]]
