"""Model-based HypoSEA estimation (EKF/UKF), robot state estimation and system identification."""
