# Overrides for `jimi launch robot ... overrides:=<this file>` when the joints are HypoSEAs
# (jimi_sim actuators: hyposea, the default of source:=sim; source:=sim_udp; hardware): the
# centroidal controller's gait inside the actuator's envelope, the values of
# jimi_control.gains.SEA_GAINS (test_launch_robot checks they agree). In-process it hops
# 112 of 112 hops at a 6 cm apex, design and as built (docs/CONTROL.md, "HypoSEA actuators").
/**/centroidal_controller:
  ros__parameters:
    torque_limit: 75.0         # stall torque at 0.95 x 42 V [N m] [102]
    K_lP: 150.0                # softer swing: the series spring cannot follow 300 / 30 [300]
    K_lD: 20.0                 # [30]
    K_thlP: 150.0              # [300]
    K_thlD: 20.0               # [30]
    friction_scale: 0.5        # margin for the torque-tracking error [-] [0.7]
    flight_damping: 5.0        # task-space flight damping (unused while flight_joint_kp > 0)
    flight_joint_kp: 100.0     # joint-space flight: PD to the IK of the swing [N m/rad] [0 = off]
    flight_joint_kd: 5.0       # [N m s/rad]
    leg_length_max: 0.72       # lift-off before the leg is straight [m]
    leg_retraction: 0.03       # [m]
    K_R: 2500.0                # softer, longer stance: joints stay under ~8 rad/s [N/m] [3800]
    stance_time: 0.25          # [s] [0.2]
    apex_height: 0.06          # [m] [0.1]
    h_R: 0.015                 # [m] [0.03]
    raibert_gain: 0.07         # foot placement on the speed error: 0.1 overcorrects here [s] [0.1]
    swing_lead: 0.2            # the lagging leg ends its swing early, per m/s commanded [s/m] [0]
