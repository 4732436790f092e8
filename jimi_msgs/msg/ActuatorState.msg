# One HypoSEA actuator as its motor board reports it (one status packet, 1 kHz).
#
# Sign conventions (SPEC.md section 5, thesis 4.19-4.31): angles in rad, positive in the
# direction the joint angle is positive (see RobotState for the joint angle definitions).
# HypoSEA kinematics: theta_j = (theta_r / G_er - theta_e) / G_je   (4.31; v2: G_er 17, G_je 1).

std_msgs/Header header      # stamp: host time the packet's sample was taken (board time mapped to the node clock)
string name                 # actuator name as configured, e.g. 'hip', 'knee'
uint16 board_id             # board id from discovery / the board YAML
uint32 sequence             # status packet sequence number from the board (wraps at 2^32)
float64 board_time          # board's own clock at sampling [s]

float64 rotor_angle         # theta_r [rad], motor rotor angle after encoder offset and direction
float64 rotor_velocity      # thetadot_r [rad/s]; NaN when the board does not report it
float64 spring_deflection   # theta_e [rad], hypocycloid (spring) angle after calibration offset
float64 joint_angle         # theta_j [rad], derived: (theta_r / G_er - theta_e) / G_je
float64 spring_torque       # tau_ee(theta_e) [N m] from the calibrated spring curve (4.4); NaN if uncalibrated

float64 motor_current       # i_m [A], q-axis equivalent current
float64 bus_voltage         # supply (bus) voltage at the board [V]
float64 applied_duty        # PWM duty actually applied, in [-1, 1]
float64 applied_voltage     # applied_duty * bus_voltage [V]

uint8 mode                  # the ActuatorCommand MODE_* the board is executing
bool armed                  # the board output stage is enabled
bool calibrated             # encoder offsets were loaded from a calibration

uint32 fault_flags          # bitwise OR of FAULT_* below
uint32 FAULT_NONE = 0
uint32 FAULT_OVERCURRENT = 1
uint32 FAULT_OVERVOLTAGE = 2        # bus over-voltage, e.g. from regeneration (4.6.4)
uint32 FAULT_UNDERVOLTAGE = 4
uint32 FAULT_OVERTEMPERATURE = 8
uint32 FAULT_ENCODER = 16
uint32 FAULT_COMMAND_TIMEOUT = 32   # no fresh command within the timeout: output is safe
uint32 FAULT_JOINT_LIMIT = 64       # joint range or foot wiring guard (SPEC.md section 7)
uint32 FAULT_ESTOP = 128
uint32 FAULT_DISARMED = 256
uint32 FAULT_COMMS = 512            # board silent / session lost (set by the driver)
uint32 FAULT_LIMIT = 1024           # a current, duty or voltage limit clamped the command
