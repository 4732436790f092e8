# centroidal_controller parameters (jimi_control). Defaults: thesis Table 5.1 + the suite's
# extensions. Every value: meaning [unit] (allowed range). Re-tunable while running with
# `ros2 param set /centroidal_controller <name> <value>` unless marked read-only.
# Use: ros2 run jimi_control centroidal_controller --ros-args --params-file <this file>
centroidal_controller:
  ros__parameters:
    robot: design  # robot description: design | as_built | path to a YAML (read-only)
    # T_Sd: desired stance time (Table 5.1) [s] (0.05 .. 1)
    stance_time: 0.2
    # T_Fd: desired flight time, used when (5.14) has no root [s] (0.05 .. 1)
    flight_time: 0.25
    # K_cP: centroidal angle gain of (5.9) (Table 5.1) [N m/rad] (0 .. 2000)
    K_cP: 50.0
    # K_cD: centroidal angular momentum gain of (5.9) (Table 5.1) [1/s] (0 .. 1000)
    K_cD: 25.0
    # K_R: virtual rocket spring stiffness (5.8) [N/m] (100 .. 100000)
    K_R: 3800.0
    # h_R: initial rocket rise per stance (5.7), then adapted to apex_height (Table 5.1: 0.1, which here gives ~0.3 m first hops) [m] (0 .. 0.6)
    h_R: 0.03
    # rocket rise of the first stance after arming, as a fraction of h_R (0: the drop is only caught; the knee no longer saturates there, delay margin 3 -> 5 ms) [-] (0 .. 1)
    first_stance_rise_scale: 0.0
    # K_lP: flight leg length P gain [1/s^2] (0 .. 5000)
    K_lP: 300.0
    # K_lD: flight leg length D gain [1/s] (0 .. 500)
    K_lD: 30.0
    # K_thetalP: flight leg angle P gain [1/s^2] (0 .. 5000)
    K_thlP: 300.0
    # K_thetalD: flight leg angle D gain [1/s] (0 .. 500)
    K_thlD: 30.0
    # damping of the least-squares flight inverse dynamics (5.3): near the straight leg it bounds the torques the leg-length error asks for (HypoSEA: ~5) [(m/s^2)^2/(N m)^2] (0 .. 100)
    flight_damping: 0.001
    # joint-space flight (0 = off, task-space inverse dynamics (5.3)): PD on the joint angles that place the leg on the swing reference by IK on a fixed knee branch [N m/rad] (0 .. 2000)
    flight_joint_kp: 0.0
    # joint-space flight: D gain on the joint rates [N m s/rad] (0 .. 100)
    flight_joint_kd: 0.0
    # joint-space flight: the IK target leg length is at most this [m] (0.4 .. 0.8)
    flight_ik_max_length: 0.72
    # joint-space flight knee branch: +-1, or 0 = the sign at arming [-] (-1 .. 1)
    flight_knee_sign: 0.0
    # K_lb of (5.11): weight of the body angle in theta_c (~I_c/I_b) [-] (0 .. 10)
    K_lb: 1.0
    # weight of the virtual leg angle in theta_c (5.11 uses 1) [-] (0 .. 2)
    K_leg: 0.0
    # theta_bd of (5.11): body lean offset, thesis CCW positive [rad] (-0.6 .. 0.6)
    body_angle_target: 0.0
    # desired virtual leg length (CoM to foot) at touch-down [m] (0.3 .. 0.8)
    leg_length_touchdown: 0.68
    # mid-flight leg retraction (2nd harmonic of the swing) [m] (0 .. 0.3)
    leg_retraction: 0.08
    # stance ends (lift-off requested) beyond this virtual leg length [m] (0.4 .. 0.9)
    leg_length_max: 0.74
    # foot placement gain on the speed error (Raibert) [s] (0 .. 0.5)
    raibert_gain: 0.1
    # per-hop integral gain of the foot placement on the hop speed error [s] (0 .. 0.5)
    raibert_integral: 0.01
    # the swing reaches its touch-down target early, by this share of the predicted flight per m/s of commanded speed (at least half the flight is left; 0 = at touch-down) [s/m] (0 .. 1)
    swing_lead: 0.0
    # the landing torques replace the swing when the touch-down is due within this time (0 = two control periods; a series-elastic leg needs longer, docs/CONTROL.md) [s] (0 .. 0.05)
    landing_hold: 0.0
    # limit of the touch-down virtual leg angle from the vertical [rad] (0.05 .. 1.2)
    max_leg_angle: 0.5
    # commanded forward speed is clamped here [m/s] (0 .. 3)
    speed_limit: 1.5
    # default apex command: CoM rise above its lift-off height [m] (0.02 .. 0.3)
    apex_height: 0.1
    # hop-to-hop integral adaptation of h_R on the apex height error [-] (0 .. 2)
    apex_gain: 0.12
    # proportional term of h_R on the last apex height error [-] (0 .. 2)
    apex_kp: 0.25
    # the QP uses mu_ctrl = friction_scale * mu (robot YAML) [-] (0.05 .. 1)
    friction_scale: 0.7
    # below this F_zd the QP cone narrows (mu F_zd / ramp): light contact at touch-down and lift-off carries little horizontal force [N] (0 .. 1000)
    cone_ramp_force: 60.0
    # push-off (CoM rising): the QP cone narrows from full at this F_zd to zero at liftoff_taper_end_force, so F_x is gone before the foot unloads (0 = off; on HypoSEAs with liftoff_hip_hold it removes the lift-off slides, docs/CONTROL.md) [N] (0 .. 2000)
    liftoff_taper_force: 0.0
    # F_zd at which the push-off taper reaches F_x = 0 [N] (0 .. 2000)
    liftoff_taper_end_force: 0.0
    # after lift-off is requested the hip keeps its last stance torque while the knee starts the swing, until the estimated F_z is 0 or this long (0 = off) [s] (0 .. 0.05)
    liftoff_hip_hold: 0.0
    # 1: after the lift-off condition keep the stance law at F_zd = 0 until the foot is seen to leave; 0: swing at once (pushes a light foot sideways) [-] (0 .. 1)
    unload_until_liftoff: 0.0
    # longest unloading before the swing starts anyway [s] (0 .. 0.2)
    unload_time: 0.02
    # F_zd is at least this until lift-off is requested (a definite contact right after touch-down, where the rocket (5.8) starts at 0) [N] (0 .. 200)
    min_stance_force: 20.0
    # rising CoM and F_zd below this -> lift-off requested [N] (0 .. 500)
    liftoff_force: 30.0
    # QP weight on vertical GRF tracking [1/N^2] (1e-06 .. 1e+06)
    w_grf: 1.0
    # QP weight on CoM torque tracking [1/(N m)^2] (1e-06 .. 1e+06)
    w_com_torque: 2.0
    # QP regularization on accelerations/torques [-] (1e-09 .. 1)
    w_reg: 1.0e-05
    # QP weight on torque change per step (0 = off; SEA smoothing) [1/(N m)^2] (0 .. 1000)
    w_torque_rate: 0.0
    # the stance QP acts on the state predicted this far ahead (last QP accelerations): the torque is held for a control period while the GRF moves fast near lift-off [s] (0 .. 0.002)
    stance_lookahead: 0.0005
    # a QP solve longer than this is late -> fallback torque [s] (1e-05 .. 0.1)
    qp_time_limit: 0.0008
    # joint torque limit; 0 = from the HypoSEA capabilities [N m] (0 .. 500)
    torque_limit: 0.0
    # consecutive contact samples to declare touch-down [samples] (1 .. 50)
    touchdown_debounce: 1.0
    # consecutive no-contact samples to declare lift-off [samples] (1 .. 50)
    liftoff_debounce: 3.0
    # minimum dwell in a phase (anti-chatter) [s] (0 .. 0.5)
    min_phase_time: 0.04
    # vertical GRF above which the foot is taken as loaded [N] (0 .. 500)
    contact_force_threshold: 15.0
    # foot height below which it may be in contact [m] (0 .. 0.1)
    contact_height_threshold: 0.005
    # robot_state older than this -> safe mode (stale state) [s] (0.001 .. 1)
    state_timeout: 0.02
    # |theta_b| beyond this -> fallen (safe mode, latched) [rad] (0.1 .. 3)
    fall_body_angle: 0.9
    # CoM height below this -> fallen (safe mode, latched) [m] (0 .. 1.5)
    fall_com_height: 0.35
    # safe torque = -safe_damping * joint rate [N m s/rad] (0 .. 50)
    safe_damping: 2.0
    # |safe torque| limit [N m] (0 .. 100)
    safe_torque_limit: 10.0
    # control loop rate (timer period 1/rate) [Hz] (50 .. 5000) (read-only)
    rate: 1000.0
