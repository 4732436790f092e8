"""Pinocchio + OSQP centroidal momentum balancing controller and HypoSEA torque control."""
