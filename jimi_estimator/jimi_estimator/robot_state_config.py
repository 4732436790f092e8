"""Tuning of the robot state estimator (StateConfig), validated when built."""

from __future__ import annotations

from dataclasses import dataclass

from jimi_estimator.errors import EstimatorParameterError, check_range

BACKENDS = ('compiled', 'pinocchio')
HISTORY = 0.2  # inputs kept for latency matching (joint angles, EKF displacement) [s]
MAX_GAP = 0.1  # a longer silence of the joints restarts the joint rate filters and the EKF [s]


@dataclass(frozen=True)
class StateConfig:
    """Tuning of the robot state estimator (validated)."""

    pose_timeout: float = 0.03  # a body pose older than this is stale [s]
    joints_timeout: float = 0.02  # joint angles older than this are stale [s]
    switch_time_constant: float = 0.1  # decay of the switch offset [s]
    position_std: float = 5e-4  # Vicon position noise [m]
    angle_std: float = 2e-3  # Vicon angle noise [rad]
    accel_std: float = 2.0  # white-acceleration process noise of the base [m/s^2, rad/s^2]
    contact_height: float = 0.002  # foot height below which touchdown is possible [m]
    contact_speed: float = 0.3  # touchdown: the foot does not rise faster than this [m/s]
    touchdown_speed: float = 0.1  # ... and comes down faster than this, or pushes [m/s]
    base_model: str = 'momentum'  # 'momentum' (centroidal EKF) or 'kinematic' (CV filter)
    liftoff_height: float = 0.008  # foot height above which the foot is in flight [m]
    liftoff_force: float = 1.0  # stance ends when the vertical contact force is below [N]
    contact_force: float = 20.0  # ... once it was above this in the stance [N]
    contact_samples: int = 2  # consecutive joint samples that confirm a contact change [-]
    # No touchdown this soon after a lift-off unless the foot is well below the ground: the
    # leg's retraction right after lift-off reads, through differentiated encoders, as a foot
    # coming down (seen live: touchdowns 4 ms after lift-off, each absorbing the momentum)
    min_flight: float = 0.02  # [s]
    momentum_std: float = 0.5  # flight model error of the centroidal momentum [N, N m]
    pose_std: float = 0.02  # base pose random walk beside the momentum [m/sqrt(s), rad/sqrt(s)]
    external_force_std: float = 20.0  # random walk of a force besides the foot's [N/sqrt(s)]
    grf_std: float = 300.0  # stance: unknown ground force (white) [N]
    impulse_std: float = 5.0  # touchdown impulse through the foot [N s]
    foot_speed_std: float = 0.01  # stance: zero foot velocity pseudo-measurement [m/s]
    # Joint rates from a constant-velocity Kalman filter on the joint angles, with this white
    # acceleration [rad/s^2/sqrt(Hz)]; 0 = the rates as given (or differentiated). The driver
    # differentiates encoder angles: the hypocycloid's counts step theta_j by 2 pi / counts
    # (0.77 mrad at 8192), ~0.3 rad/s rms of rate noise at 1 kHz that the momentum EKF turns
    # into a noisy body rate. The angle noise is that quantization (uniform: step / sqrt(12)).
    joint_accel_std: float = 0.0
    backend: str = 'compiled'  # rigid-body and EKF evaluation: 'compiled' or 'pinocchio'

    def __post_init__(self) -> None:
        """Validate."""
        if self.backend not in BACKENDS:
            raise EstimatorParameterError(
                f'backend = {self.backend!r}: allowed {", ".join(BACKENDS)}'
            )
        check_range('joint_accel_std', self.joint_accel_std, 0.0, 1e6)
        check_range('pose_timeout', self.pose_timeout, 1e-4, 10.0)
        check_range('joints_timeout', self.joints_timeout, 1e-4, 10.0)
        check_range('switch_time_constant', self.switch_time_constant, 1e-4, 10.0)
        check_range('position_std', self.position_std, 1e-7, 1.0)
        check_range('angle_std', self.angle_std, 1e-7, 1.0)
        check_range('accel_std', self.accel_std, 1e-3, 1e5)
        check_range('contact_height', self.contact_height, 0.0, 1.0)
        check_range('contact_speed', self.contact_speed, 0.0, 100.0)
        check_range('touchdown_speed', self.touchdown_speed, 0.0, 100.0)
        if self.base_model not in ('momentum', 'kinematic'):
            raise EstimatorParameterError(
                f'base_model = {self.base_model!r}: allowed momentum, kinematic'
            )
        check_range('liftoff_height', self.liftoff_height, self.contact_height, 1.0)
        check_range('contact_force', self.contact_force, -1e4, 1e4)
        check_range('liftoff_force', self.liftoff_force, -1e4, self.contact_force)
        check_range('contact_samples', self.contact_samples, 1, 1000)
        check_range('min_flight', self.min_flight, 0.0, 1.0)
        check_range('momentum_std', self.momentum_std, 1e-6, 1e4)
        check_range('pose_std', self.pose_std, 0.0, 100.0)
        check_range('external_force_std', self.external_force_std, 0.0, 1e5)
        check_range('grf_std', self.grf_std, 1e-3, 1e6)
        check_range('impulse_std', self.impulse_std, 0.0, 1e4)
        check_range('foot_speed_std', self.foot_speed_std, 1e-5, 10.0)
