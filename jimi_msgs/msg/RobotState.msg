# Full planar state of JIMI (SPEC.md section 2; thesis 3.13-3.24, 5.4-5.6).
#
# Frames and angles, used everywhere in the suite:
# - The robot moves in the sagittal plane, the x-z plane of the fixed frame 'world' (REP 103:
#   x forward, y left, z up). The thesis' planar axes map as thesis x -> x, thesis y -> z,
#   thesis z (out of the page) -> -y.
# - Link angles theta_* are the thesis' angles: measured from the vertical, positive
#   counter-clockwise in the thesis' drawing, i.e. a rotation of +theta about -y, which is a
#   pitch of -theta about ROS +y.
# - Joint angles: knee = theta_shank - theta_thigh, hip = theta_thigh - theta_body, the
#   coordinates conjugate to the joint torques of the incidence matrix D_j (3.25-3.26).

std_msgs/Header header      # stamp: time the state refers to; frame_id: 'world'

# Generalized coordinates q = [theta_s, theta_t, theta_b, x_f, z_f] and their rates.
float64 theta_shank         # [rad]
float64 theta_thigh         # [rad]
float64 theta_body          # [rad]
float64 foot_x              # [m], world
float64 foot_z              # [m], world (height above the ground plane z = 0)
float64 theta_shank_rate    # [rad/s]
float64 theta_thigh_rate    # [rad/s]
float64 theta_body_rate     # [rad/s]
float64 foot_x_rate         # [m/s]
float64 foot_z_rate         # [m/s]

float64 knee_angle          # theta_shank - theta_thigh [rad]
float64 hip_angle           # theta_thigh - theta_body [rad]
float64 knee_rate           # [rad/s]
float64 hip_rate            # [rad/s]

# Mass centroid (CoM) and centroidal momenta (5.6).
float64 total_mass          # [kg]
float64 com_x               # [m], world
float64 com_z               # [m], world
float64 com_x_rate          # [m/s]
float64 com_z_rate          # [m/s]
float64 p_cx                # linear momentum, x [kg m/s]
float64 p_cz                # linear momentum, z (the thesis' p_cy) [kg m/s]
float64 l_c                 # angular momentum about the CoM, thesis CCW positive [kg m^2/s]

# Virtual leg from the CoM to the foot (5.4-5.5).
float64 leg_angle           # angle of (foot - CoM) from the downward vertical, thesis CCW positive [rad]
float64 leg_length          # |foot - CoM| [m]
float64 leg_angle_rate      # [rad/s]
float64 leg_length_rate     # [m/s]

uint8 CONTACT_UNKNOWN = 0
uint8 CONTACT_FLIGHT = 1
uint8 CONTACT_STANCE = 2
uint8 contact
float64 grf_x               # ground reaction force on the foot, world x [N]
float64 grf_z               # ground reaction force on the foot, world z [N]

string source_body          # Vicon body the state was built from ('' if none)
float64 pose_age            # age of the newest pose used [s]
uint32 status_flags         # bitwise OR of STATUS_* below
uint32 STATUS_OK = 0
uint32 STATUS_POSE_STALE = 1       # no fresh Vicon pose: state propagated from joints + dynamics
uint32 STATUS_JOINTS_STALE = 2     # no fresh joint angles
uint32 STATUS_BODY_SWITCHED = 4    # the source body changed in this update
uint32 STATUS_GROUND_TRUTH = 8     # published by the simulator from ground truth
