# Status of the centroidal momentum balancing controller (SPEC.md section 4; thesis chapter 5).

std_msgs/Header header      # stamp: time of the control step
builtin_interfaces/Time state_stamp # stamp of the robot_state this step judged (zero: none yet)

uint8 PHASE_FLIGHT = 0
uint8 PHASE_STANCE = 1
uint8 phase
float64 sigma               # flight phase in [0, pi] (5.15); stance: progress t / T_S in [0, 1]
uint32 hop_count            # completed hops (lift-offs) since armed
builtin_interfaces/Time last_touchdown
builtin_interfaces/Time last_liftoff
float64 apex_height         # CoM height at the last apex [m]
float64 apex_height_target  # commanded apex height [m]
float64 forward_speed_target # commanded forward speed [m/s]
float64 forward_speed       # mean CoM x speed over the last hop [m/s]

float64 desired_grf_x       # [N], world
float64 desired_grf_z       # [N], world
float64 estimated_grf_x     # [N], world
float64 estimated_grf_z     # [N], world
float64 desired_com_torque  # tau_c (5.9) [N m]
float64 knee_torque         # commanded knee torque [N m]
float64 hip_torque          # commanded hip torque [N m]

float64 qp_solve_time       # wall time of the last QP solve [s]
uint8 QP_NOT_RUN = 0
uint8 QP_SOLVED = 1
uint8 QP_INACCURATE = 2
uint8 QP_FAILED = 3
uint8 QP_LATE = 4
uint8 qp_status
uint32 qp_failures          # failed or late solves since start (safe torque used instead)
uint32 step_overruns        # control steps that missed their period
uint32 friction_cone_violations # desired GRFs that had to be clipped into the cone

uint8 SAFETY_DISARMED = 0
uint8 SAFETY_ARMED = 1
uint8 SAFETY_ESTOP = 2
uint8 SAFETY_STALE_STATE = 3
uint8 SAFETY_FALLEN = 4
uint8 SAFETY_FAULT = 5
uint8 safety_state
string safety_reason        # human-readable cause of the last safe-mode entry
