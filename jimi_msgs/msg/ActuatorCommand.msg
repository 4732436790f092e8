# Command for one HypoSEA actuator. The receiver (driver and board) enforces the limits below
# and its own configured limits, whichever is tighter; a command older than the receiver's
# timeout is replaced by the safe output (zero duty).

std_msgs/Header header      # stamp: time the command was computed (node clock)
string name                 # actuator name, e.g. 'hip', 'knee'

uint8 MODE_DISABLED = 0     # output stage off (zero duty)
uint8 MODE_DUTY = 1         # setpoint: PWM duty in [-1, 1]
uint8 MODE_VOLTAGE = 2      # setpoint: motor voltage [V]; duty = v / bus voltage (4.29)
uint8 MODE_CURRENT = 3      # setpoint: motor current [A] (board current loop)
uint8 MODE_JOINT_TORQUE = 4 # setpoint: joint torque [N m] (torque loop of 4.25-4.29)
uint8 mode
float64 setpoint            # unit depends on mode (see above)

float64 max_current         # |i_m| limit [A]; 0 = receiver default
float64 max_duty            # |duty| limit in [0, 1]; 0 = receiver default
float64 max_voltage         # |v_m| limit [V]; 0 = receiver default

uint32 status_sequence      # ActuatorState.sequence this command answers (0 = none): latency tracing
