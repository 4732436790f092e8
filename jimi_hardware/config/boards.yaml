# Motor boards of JIMI: one entry per board, keyed by the actuator name used in topics
# (actuators/<name>/state, actuators/<name>/command). Loaded by motor_board_driver
# (parameter boards_file) and validated by jimi_hardware/board_config.py: an unknown key, a
# missing key without default or a value out of range is refused with its allowed range.
# This file is for the robot: addresses '' are learned by discovery (broadcast DISCOVER).
# For the simulator's emulated boards on loopback use boards_sim.yaml.
#
# Keys (default in brackets when optional):
#   board_id                  board id in ANNOUNCE/STATUS [-], 0..65534, unique
#   address                   board IPv4; '' = learn from discovery ['']
#   port                      board UDP port [47001]
#   actuator                  key under `actuators` of the robot description (G_er, G_je, spring)
#   rotor_direction           +1/-1: sign from rotor encoder counts to theta_r [-]
#   hypo_direction            +1/-1: sign from hypocycloid encoder counts to theta_e [-]
#   counts_per_rev            encoder resolution, checked against ANNOUNCE [counts/rev] [8192]
#   status_rate_hz            STATUS rate requested in SESSION_START [Hz] [1000]
#   board_command_timeout_ms  board-side watchdog: zero duty after this command silence [ms] [50]
#   session_timeout_ms        board closes the session after this host silence [ms] [500]
#   max_current               |motor current| limit [A] (measured above it: safe output)
#   max_duty                  |PWM duty| limit [0, 1]
#   max_voltage               |motor voltage| limit [V] (boards are limited to 48 V, 4.7)
#   joint_min, joint_max      soft joint range [rad]: commands driving further out are zeroed
#   wiring_limit              |theta_j| at which the cables through the joint are at risk
#                             (foot continuous rotation, thesis 8.1): latched disarm [rad] [inf]
#   reference_angle           joint angle at the calibration hard stop [rad] [0.0]
#   reference_direction       +1/-1: direction calibration drives the joint to that stop [-1]
boards:
  hip:
    board_id: 1
    address: ''
    port: 47001
    actuator: hip
    rotor_direction: 1
    hypo_direction: 1
    counts_per_rev: 8192       # [counts/rev] (Table 4.1)
    status_rate_hz: 1000       # [Hz]
    board_command_timeout_ms: 50   # [ms]
    session_timeout_ms: 500    # [ms]
    max_current: 20.0          # [A]
    max_duty: 0.95             # [-]
    max_voltage: 42.0          # [V]
    joint_min: -2.5            # [rad] (placeholder: identify on the robot)
    joint_max: 2.5             # [rad]
    wiring_limit: .inf         # [rad] hip cables pass through the joint axis (Fig 8.7)
    reference_angle: -2.5      # [rad] hip folded against its stop (placeholder)
    reference_direction: -1
  knee:
    board_id: 2
    address: ''
    port: 47001
    actuator: knee
    rotor_direction: 1
    hypo_direction: 1
    counts_per_rev: 8192
    status_rate_hz: 1000
    board_command_timeout_ms: 50
    session_timeout_ms: 500
    max_current: 20.0
    max_duty: 0.95
    max_voltage: 42.0
    joint_min: -2.8            # [rad] (placeholder)
    joint_max: 2.8             # [rad]
    wiring_limit: 3.5          # [rad] the foot may rotate continuously and cut its wiring (8.1)
    reference_angle: 2.8       # [rad] leg folded against its stop (placeholder)
    reference_direction: 1
