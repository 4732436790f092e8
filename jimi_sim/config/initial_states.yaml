# Named initial states of the JIMI simulator (jimi_sim.physics: Simulator.reset(name)).
# Coordinates are the thesis' q = [theta_s, theta_t, theta_b, x_f, y_f] (RobotState.msg):
#   theta_shank, theta_thigh, theta_body: link angles from the vertical, thesis CCW positive [rad]
#   foot_x [m]: world x of the point foot; foot_z [m]: height of the foot ABOVE the terrain under it
#   *_rate: time derivatives [rad/s] / [m/s] (default 0)
#   contact: 'stance' (foot pinned where it stands; foot_z must be 0) or 'flight'
#   spring_deflection: initial theta_e of each HypoSEA [rad] (default 0, hyposea mode only)
standing:
  theta_shank: 0.30        # knee behind the foot, leg bent ~0.6 rad at the knee
  theta_thigh: -0.30
  theta_body: -0.12        # torso leaning slightly forward: CoM close above the foot
  foot_x: 0.0
  foot_z: 0.0
  contact: stance
drop:
  theta_shank: 0.30        # the standing posture, released 0.2 m above the ground
  theta_thigh: -0.30
  theta_body: -0.12
  foot_x: 0.0
  foot_z: 0.20
  contact: flight
drop_high:
  theta_shank: 0.20        # touch-down knee angle 0.4 rad, 0.5 m drop (impact ~3 m/s)
  theta_thigh: -0.20
  theta_body: 0.0
  foot_x: 0.0
  foot_z: 0.50
  contact: flight
hop_apex:
  theta_shank: 0.35        # apex of a forward hop: 0.15 m foot clearance, 1 m/s forward
  theta_thigh: -0.25
  theta_body: -0.05
  foot_x: 0.0
  foot_z: 0.15
  foot_x_rate: 1.0
  contact: flight
hung:
  theta_shank: 0.30        # the standing posture in the bring-up harness, the foot 0.15 m clear
  theta_thigh: -0.30       # (harness: true holds the torso here; the leg swings free)
  theta_body: 0.0
  foot_x: 0.0
  foot_z: 0.15
  contact: flight
