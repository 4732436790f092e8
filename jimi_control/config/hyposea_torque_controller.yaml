# hyposea_torque_controller parameters (jimi_control, thesis 4.25-4.29). All read-only.
# Use: ros2 run jimi_control hyposea_torque_controller --ros-args --params-file <this file>
hyposea_torque_controller:
  ros__parameters:
    robot: design          # robot description: design | as_built | path to a YAML
    actuators: [hip, knee] # actuators to run a torque loop for
    output: voltage        # voltage -> MODE_VOLTAGE [V]; duty -> MODE_DUTY [-1, 1]; joint_torque -> MODE_JOINT_TORQUE [N m] (the board's loop)
    K_P: 20.0              # rotor torque per deflection error (4.26) [N m/rad] (0 .. 1000)
    K_D: 0.3               # rotor torque per deflection rate error (4.26) [N m s/rad] (0 .. 100)
    K_i: 0.0               # voltage per current error, added to (4.28) [V/A] (0 .. 1000)
    max_current: 0.0       # |i_md| limit; 0 = the actuator's max_current [A] (0 .. 500)
    max_duty: 0.95         # |duty| limit [-] (0 .. 1)
    timeout: 0.02          # torque command or actuator state older than this -> disabled [s]
