"""The centroidal momentum balancing controller of thesis chapter 5, as a pure core.

`CentroidalController.step(t, state)` takes the estimated state at node time t [s] and returns
the joint torques [hip, knee] [N m] and a `ControlStatus`. No ROS here: the node converts
messages, calls `step` at 1 kHz and publishes.

Stance: vertical GRF by the rising virtual rocket (5.7-5.8), CoM torque by the PD law (5.9) on
the centroidal angle (5.11), both tracked by the stance QP (stance_qp.py) inside the friction
cone and the torque limits. Flight: touch-down prediction (5.12-5.14), phase sigma (5.15), the
leg swing (flight.py) towards the Raibert foot placement for the commanded speed, tracked by
inverse dynamics (5.3) with PD feedback (Table 5.1 gains). Apex height: the rocket rise h_R is
adapted hop to hop so that the measured apex (CoM rise above its lift-off height) meets the
command.

Safety (checked every step, in this order): e-stop (latched while asserted), disarmed, state
older than `state_timeout` (stale), body angle or CoM height out of range (fallen; latched until
disarm), non-finite state (fault). Any of them -> safe torque (joint damping, small limit).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum
import math

import numpy as np
from numpy.typing import NDArray

from jimi_common.contact import Contact
from jimi_control.dynamics import RobotDynamics, Snapshot, finite
from jimi_control.errors import ControlParameterError, QPError, StateError
from jimi_control.flight import (
    SwingPoint,
    flight_sigma,
    flight_torques,
    foot_placement_angle,
    leg_from_polar,
    leg_polar_state,
    polar_leg_acceleration,
    swing_trajectory,
    time_to_touchdown,
    touchdown_com_height,
)
from jimi_control.gains import ControlGains, check
from jimi_control.phase import ContactEvidence, Phase, PhaseMachine, foot_loaded
from jimi_control.stance_qp import (
    QPResult,
    StanceQP,
    StanceTargets,
    analytic_stance_torques,
    build_qp,
)
from jimi_description.hyposea import spring_torque
from jimi_description.model import IDX_BODY, IDX_HIP, IDX_KNEE
from jimi_description.params import RobotParams

FloatArray = NDArray[np.float64]


MIN_SWING_SHARE = 0.5  # swing_lead ends the swing at no less than this share of the flight


class Safety(IntEnum):
    """Safety state (values match jimi_msgs/ControllerStatus SAFETY_*)."""

    DISARMED = 0
    ARMED = 1
    ESTOP = 2
    STALE_STATE = 3
    FALLEN = 4
    FAULT = 5


class QPStatus(IntEnum):
    """QP status (values match jimi_msgs/ControllerStatus QP_*)."""

    NOT_RUN = 0
    SOLVED = 1
    INACCURATE = 2
    FAILED = 3
    LATE = 4


_QP_CODES = {
    'solved': QPStatus.SOLVED,
    'inaccurate': QPStatus.INACCURATE,
    'failed': QPStatus.FAILED,
    'late': QPStatus.LATE,
}


@dataclass
class EstimatedState:
    """The controller's input: model coordinates plus contact evidence."""

    stamp: float  # time the state refers to [s] (node clock)
    q: FloatArray  # [x_h, z_h, theta_b, hip, knee] [m, m, rad, rad, rad]
    v: FloatArray  # dq/dt
    contact: int = Contact.UNKNOWN  # RobotState.contact: a Contact value
    grf: FloatArray = field(default_factory=lambda: np.full(2, np.nan))  # (x, z) [N]


@dataclass
class ControlStatus:
    """Everything jimi_msgs/ControllerStatus reports (times in seconds of the node clock)."""

    stamp: float = 0.0
    state_stamp: float = 0.0  # stamp of the state this step judged [s] (0: none yet)
    phase: int = Phase.FLIGHT
    sigma: float = 0.0
    hop_count: int = 0
    last_touchdown: float = 0.0
    last_liftoff: float = 0.0
    apex_height: float = 0.0
    apex_height_target: float = 0.0
    forward_speed_target: float = 0.0
    forward_speed: float = 0.0
    desired_grf_x: float = 0.0
    desired_grf_z: float = 0.0
    estimated_grf_x: float = 0.0
    estimated_grf_z: float = 0.0
    desired_com_torque: float = 0.0
    knee_torque: float = 0.0
    hip_torque: float = 0.0
    qp_solve_time: float = 0.0
    qp_status: int = QPStatus.NOT_RUN
    qp_failures: int = 0
    step_overruns: int = 0
    friction_cone_violations: int = 0
    safety_state: int = Safety.DISARMED
    safety_reason: str = 'not armed'
    rocket_rise: float = 0.0  # current adapted h_R [m] (not in the message; diagnostics)
    bad_states: int = 0  # non-finite / malformed states met (diagnostics)


def hyposea_torque_limits(params: RobotParams) -> FloatArray:
    """|tau_j| capability [hip, knee] [N m]: spring at its usable deflection and motor current.

    tau_j <= G_je tau_ee(theta_e,max) (4.4, 4.19) and tau_j <= G_je G_er K_T i_max (4.19, 4.27).
    """
    limits = []
    for name in ('hip', 'knee'):
        p = params.actuators.get(name)
        if p is None:
            limits.append(100.0)
            continue
        spring = p.G_je * float(spring_torque(p.max_deflection, p))
        motor = p.G_je * p.G_er * p.K_T * p.max_current
        limits.append(min(spring, motor))
    return np.array(limits)


class CentroidalController:
    """Chapter-5 hopping controller with the stance QP, foot placement and safety."""

    def __init__(
        self,
        robot: RobotParams,
        gains: ControlGains | None = None,
        model: RobotParams | None = None,
        backend: str = 'compiled',
    ):
        """robot: the description (friction, limits); model: the dynamics model (default robot).

        Pass a different `model` (e.g. robot.with_scaled_inertia(1.1)) to study model error.
        backend: 'compiled' (jimi_description.planar) or 'pinocchio' (the reference).
        """
        self.robot = robot
        self.dyn = RobotDynamics(model if model is not None else robot, backend)
        self.gravity = (model if model is not None else robot).plane_gravity  # the belief
        self.mu = robot.ground.friction
        self._hyposea_limits = hyposea_torque_limits(robot)
        self.gains = gains if gains is not None else ControlGains.defaults()
        self._pending_gains: ControlGains | None = None
        self._apply_gains(self.gains)
        self.qp = StanceQP(self.gains.qp_time_limit)
        self.phase = PhaseMachine(
            int(self.gains.touchdown_debounce),
            int(self.gains.liftoff_debounce),
            self.gains.min_phase_time,
        )
        self.status = ControlStatus()
        self.speed_target = 0.0
        self.apex_target = self.gains.apex_height
        self.rocket_rise = self.gains.h_R  # h_R in use [m]
        self._rise_integral = self.gains.h_R  # its integral part [m]
        self.armed = False
        self.estop = False
        self._fallen_reason = ''
        self._need_phase_init = True
        self._td = (0.0, 0.0, 0.0)  # (t, com_x, com_z) at touch-down
        self._lo = (0.0, 0.0, 0.62, 0.0)  # (t, leg angle, leg length, com_z) at lift-off
        self._prev_td: tuple[float, float] | None = None
        self._rising = False
        self._liftoff_request = False
        self._placement_bias = 0.0  # integral term of the foot placement [m]
        self._tau_previous = np.zeros(2)  # last commanded torques [N m]
        self._qdd_previous: FloatArray | None = None  # last stance QP accelerations, or None
        self._unloading = False  # stance law at F_zd = 0 until the foot leaves
        self._unload_start = 0.0  # [s]
        # hip torque [N m] held at the start of the swing (liftoff_hip_hold), None: not held
        self._held_hip: float | None = None
        self._stance_hip = 0.0  # the last stance hip torque [N m]
        self._knee_sign = 0.0  # joint-space flight knee branch (0 = not chosen yet)
        self._ik_prev: FloatArray | None = None  # last flight IK joint solution [hip, knee]
        self.status.apex_height_target = self.apex_target
        self.status.rocket_rise = self.rocket_rise

    # ---------------------------------------------------------------- configuration
    def _apply_gains(self, gains: ControlGains) -> None:
        """Torque limits: the HypoSEA capability, or torque_limit [N m] when that is > 0."""
        if gains.torque_limit > 0.0:
            self.torque_limit = np.full(2, gains.torque_limit)
        else:
            self.torque_limit = self._hyposea_limits.copy()

    def request_gains(self, gains: ControlGains) -> None:
        """Queue a validated gain set; the next `step` swaps it in before it computes anything.

        For callers on another thread (the node's parameter callback): the queue is a single
        reference assignment and the swap happens on the control thread, so a step never sees
        half of an update.
        """
        if not isinstance(gains, ControlGains):
            raise ControlParameterError(f'expected ControlGains, got {type(gains).__name__}')
        self._pending_gains = gains

    @property
    def latest_gains(self) -> ControlGains:
        """The gains the next step will use (a queued set, else the current one)."""
        pending = self._pending_gains
        return pending if pending is not None else self.gains

    def set_gains(self, gains: ControlGains) -> None:
        """Swap in a new validated gain set now (same thread as `step`)."""
        if not isinstance(gains, ControlGains):
            raise ControlParameterError(f'expected ControlGains, got {type(gains).__name__}')
        old = self.gains
        self._apply_gains(gains)
        self.qp.time_limit = gains.qp_time_limit
        self.phase.touchdown_samples = int(gains.touchdown_debounce)
        self.phase.liftoff_samples = int(gains.liftoff_debounce)
        self.phase.min_phase_time = gains.min_phase_time
        if gains.h_R != old.h_R:
            self.rocket_rise = self._rise_integral = gains.h_R
        if gains.apex_height != old.apex_height:
            self.apex_target = gains.apex_height
        self.gains = gains

    def set_speed_target(self, speed: float) -> None:
        """Commanded forward CoM speed [m/s], clamped to +-speed_limit; non-finite refused."""
        if not math.isfinite(speed):
            raise ControlParameterError(f'cmd_vel linear.x = {speed} is not finite')
        lim = self.gains.speed_limit
        self.speed_target = min(max(float(speed), -lim), lim)

    def set_apex_target(self, height: float) -> None:
        """Commanded apex height (CoM rise above lift-off) [m], within the apex_height range."""
        self.apex_target = check('apex_height', height)

    def arm(self, on: bool) -> tuple[bool, str]:
        """Arm or disarm; arming is refused while the e-stop is asserted."""
        if on and self.estop:
            return False, 'refused: e-stop asserted'
        self.armed = bool(on)
        self._fallen_reason = ''
        self._need_phase_init = True
        return True, 'armed' if on else 'disarmed'

    def set_estop(self, on: bool) -> None:
        """E-stop: while true, safe torque; releasing it leaves the controller disarmed."""
        if on:
            self.armed = False
        self.estop = bool(on)

    # ---------------------------------------------------------------- main step
    def step(self, t: float, state: EstimatedState | None) -> tuple[FloatArray, ControlStatus]:
        """One control step at node time t [s]; returns (tau [hip, knee] [N m], status)."""
        pending, self._pending_gains = self._pending_gains, None
        if pending is not None:
            self.set_gains(pending)
        st = self.status
        st.stamp = t
        st.state_stamp = state.stamp if state is not None else 0.0
        st.apex_height_target = self.apex_target
        st.forward_speed_target = self.speed_target
        safety, reason = self._safety(t, state)
        if safety != Safety.ARMED or state is None:
            st.safety_state, st.safety_reason = int(safety), reason
            return self._safe_torque(state), st
        try:
            snap = self.dyn.snapshot(state.q, state.v)
        except StateError as exc:
            st.bad_states += 1
            st.safety_state, st.safety_reason = int(Safety.FAULT), str(exc)
            return self._safe_torque(None), st
        st.safety_state, st.safety_reason = int(Safety.ARMED), ''
        grf = state.grf
        grf_x, grf_z = float(grf[0]), float(grf[1])
        st.estimated_grf_x = grf_x if math.isfinite(grf_x) else 0.0
        st.estimated_grf_z = grf_z if math.isfinite(grf_z) else 0.0
        loaded = foot_loaded(
            ContactEvidence(state.contact, float(grf[1]), snap.foot[1], snap.foot_vel[1]),
            self.gains.contact_force_threshold,
            self.gains.contact_height_threshold,
        )
        if self._need_phase_init:
            self._init_phase(t, snap, loaded)
        # The phase is decided first, so the step that sees the touch-down already runs the
        # stance QP; a lift-off requested by the stance law takes effect on the next step.
        event = self.phase.update(t, loaded, self._liftoff_request)
        if event == 'touchdown':
            self._on_touchdown(t, snap)
        elif event == 'liftoff':
            self._on_liftoff(t, snap)
        if self.phase.phase == Phase.STANCE:
            tau, self._liftoff_request = self._stance(t, snap, self._predicted(state, snap))
            self._stance_hip = float(tau[0])
        else:
            tau, self._liftoff_request = self._flight(t, snap), False
            self._qdd_previous = None
            if self._held_hip is not None and (
                grf_z <= 0.0 or not t - self._lo[0] < self.gains.liftoff_hip_hold
            ):
                self._held_hip = None  # the foot is off (or the hold is over): swing
            if self._held_hip is not None:
                # The foot is still unloading: the swing's hip torque would push it sideways
                # (the knee's lifts it); the hip keeps its stance torque until it is off.
                tau = np.array([self._held_hip, tau[1]])
        st.phase = int(self.phase.phase)
        st.hip_torque, st.knee_torque = float(tau[0]), float(tau[1])
        self._tau_previous = np.array(tau, dtype=float)
        st.rocket_rise = self.rocket_rise
        return tau, st

    # ---------------------------------------------------------------- safety
    def _safety(self, t: float, state: EstimatedState | None) -> tuple[Safety, str]:
        g = self.gains
        if self.estop:
            return Safety.ESTOP, 'e-stop asserted'
        if not self.armed:
            return Safety.DISARMED, 'not armed'
        if state is None:
            return Safety.STALE_STATE, 'no robot_state received'
        age = t - state.stamp
        if age > g.state_timeout:
            return Safety.STALE_STATE, (
                f'robot_state is {age:.4f} s old (state_timeout {g.state_timeout} s)'
            )
        if self._fallen_reason:
            return Safety.FALLEN, self._fallen_reason
        q = state.q
        if not (finite(q) and finite(state.v)):
            self.status.bad_states += 1
            return Safety.FAULT, 'non-finite robot_state'
        com_z = self._com_height(q)
        if abs(q[IDX_BODY]) > g.fall_body_angle:
            self._fallen_reason = (
                f'fallen: |theta_b| = {abs(q[IDX_BODY]):.3f} rad > fall_body_angle '
                f'{g.fall_body_angle} rad'
            )
        elif com_z < g.fall_com_height:
            self._fallen_reason = (
                f'fallen: CoM height {com_z:.3f} m < fall_com_height {g.fall_com_height} m'
            )
        if self._fallen_reason:
            return Safety.FALLEN, self._fallen_reason
        return Safety.ARMED, ''

    def _com_height(self, q: FloatArray) -> float:
        """CoM height [m] at configuration q."""
        return self.dyn.com_height(q)

    def _safe_torque(self, state: EstimatedState | None) -> FloatArray:
        """Joint damping -safe_damping * rate, within +-safe_torque_limit [N m]."""
        self.status.sigma = 0.0
        if state is None or not finite(state.v):
            tau = np.zeros(2)
        else:
            rates = np.array([state.v[IDX_HIP], state.v[IDX_KNEE]])
            lim = self.gains.safe_torque_limit
            tau = np.clip(-self.gains.safe_damping * rates, -lim, lim)
        self.status.hip_torque, self.status.knee_torque = float(tau[0]), float(tau[1])
        self.status.qp_status = int(QPStatus.NOT_RUN)
        return tau

    # ---------------------------------------------------------------- phases
    def _init_phase(self, t: float, snap: Snapshot, loaded: bool) -> None:
        self._need_phase_init = False
        sign = self.gains.flight_knee_sign
        knee = float(snap.q[IDX_KNEE])
        self._knee_sign = math.copysign(1.0, sign if sign != 0.0 else (knee or 1.0))
        self._ik_prev = None
        self._liftoff_request = False
        if loaded:
            self.phase.reset(Phase.STANCE, t)
            self._td = (t, float(snap.com[0]), float(snap.com[1]))
        else:
            self.phase.reset(Phase.FLIGHT, t)
            self._lo = (t, snap.leg_angle, snap.leg_length, float(snap.com[1]))

    def _on_touchdown(self, t: float, snap: Snapshot) -> None:
        st = self.status
        self._unloading = False
        self._held_hip = None
        st.last_touchdown = t
        if self._prev_td is not None and t > self._prev_td[0]:
            st.forward_speed = (snap.com[0] - self._prev_td[1]) / (t - self._prev_td[0])
            error = st.forward_speed - self.speed_target
            bias = self._placement_bias + self.gains.raibert_integral * error
            self._placement_bias = min(max(bias, -0.15), 0.15)  # [m]
        self._prev_td = (t, float(snap.com[0]))
        self._td = (t, float(snap.com[0]), float(snap.com[1]))

    def _on_liftoff(self, t: float, snap: Snapshot) -> None:
        st = self.status
        self._unloading = False
        self._held_hip = self._stance_hip if self.gains.liftoff_hip_hold > 0.0 else None
        st.last_liftoff = t
        st.hop_count += 1
        self._lo = (t, snap.leg_angle, snap.leg_length, float(snap.com[1]))
        self._rising = True
        self._ik_prev = None

    def _predicted(self, state: EstimatedState, snap: Snapshot) -> Snapshot:
        """The snapshot `stance_lookahead` ahead, by the last stance QP's accelerations.

        The torque is held for a whole control period, and near lift-off the GRF that a held
        torque gives moves by tens of N within it (the joints turn at ~20 rad/s): solving for
        the middle of the period halves the force error at its end (friction cone).
        """
        lead = self.gains.stance_lookahead
        qdd = self._qdd_previous
        if lead <= 0.0 or qdd is None:
            return snap
        q = np.asarray(state.q, dtype=float)
        v = np.asarray(state.v, dtype=float)
        try:
            return self.dyn.snapshot(q + lead * v + 0.5 * lead * lead * qdd, v + lead * qdd)
        except StateError:
            return snap

    def _stance(
        self, t: float, snap: Snapshot, qp_snap: Snapshot | None = None
    ) -> tuple[FloatArray, bool]:
        """Stance law (5.7-5.11) on `snap`; the QP's dynamics from `qp_snap` (prediction)."""
        g, st = self.gains, self.status
        qp_snap = snap if qp_snap is None else qp_snap
        t_td, _, z_td = self._td
        ts = t - t_td
        # The first stance after arming catches the drop with no history to adapt from: its
        # full rise saturated the knee and left a 3 ms delay margin (docs/CONTROL.md).
        rise = self.rocket_rise * (1.0 if st.hop_count > 0 else g.first_stance_rise_scale)
        y_rocket = z_td + rise * ts / g.stance_time  # (5.7)
        fz_d = g.K_R * (y_rocket - snap.com[1])  # (5.8)
        theta_c = g.K_lb * (snap.body_angle - g.body_angle_target) + g.K_leg * snap.leg_angle
        tau_cd = -g.K_cP * theta_c - g.K_cD * snap.L_c  # (5.9, 5.11)
        st.sigma = min(ts / g.stance_time, 1.0)
        liftoff = ts > g.min_phase_time and snap.com_vel[1] > 0.0 and fz_d <= g.liftoff_force
        liftoff = liftoff or snap.leg_length > g.leg_length_max
        if not liftoff:
            fz_d = max(fz_d, g.min_stance_force)
        if g.unload_until_liftoff >= 0.5 and (liftoff or self._unloading):
            # Unload the foot with the stance law and let the contact evidence end the stance,
            # for at most unload_time (then swing: a foot resting unloaded must not stay).
            if not self._unloading:
                self._unloading, self._unload_start = True, t
            if t - self._unload_start < g.unload_time:
                liftoff = False
                fz_d = 0.0
            else:
                liftoff = True
        fz_d = max(fz_d, 0.0)
        mu = g.friction_scale * self.mu
        if g.cone_ramp_force > 0.0:
            mu *= min(fz_d / g.cone_ramp_force, 1.0)
        if g.liftoff_taper_force > 0.0 and ts > g.min_phase_time and snap.com_vel[1] > 0.0:
            # Push-off: the horizontal force fades out while F_zd falls from the taper's start
            # to its end, early enough that a series-elastic hip (slow to raise its torque
            # with its back-EMF near the bus) is at its zero-F_x torque when the foot unloads.
            span = g.liftoff_taper_force - g.liftoff_taper_end_force
            mu *= min(max((fz_d - g.liftoff_taper_end_force) / span, 0.0), 1.0)
        st.desired_grf_z = fz_d
        st.desired_com_torque = tau_cd
        r = snap.leg
        # The GRF that produces tau_cd at F_zd (5.2); the QP clips it into the cone.
        fx_wanted = (tau_cd - r[0] * fz_d) / (-r[1]) if abs(r[1]) > 1e-6 else 0.0
        if abs(fx_wanted) > mu * fz_d + 1e-9:
            st.friction_cone_violations += 1
        targets = StanceTargets(
            grf_z=fz_d,
            com_torque=tau_cd,
            mu=mu,
            torque_limit=self.torque_limit,
            w_grf=g.w_grf,
            w_com_torque=g.w_com_torque,
            w_reg=g.w_reg,
            w_torque_rate=g.w_torque_rate,
            tau_previous=self._tau_previous,
        )
        try:
            if self.dyn.backend == 'compiled':
                res: QPResult = self.qp.solve_snapshot(qp_snap, targets)
            else:
                res = self.qp.solve_qp(build_qp(qp_snap, targets))
        except QPError:
            res = QPResult(ok=False, status='failed')
        st.qp_status = int(_QP_CODES[res.status])
        st.qp_solve_time = res.solve_time
        self._qdd_previous = res.qdd.copy() if res.ok else None
        if res.ok:
            tau = np.clip(res.tau, -self.torque_limit, self.torque_limit)
            st.desired_grf_x, st.desired_grf_z = float(res.grf[0]), float(res.grf[1])
        else:
            st.qp_failures += 1
            fx = min(max(fx_wanted, -mu * fz_d), mu * fz_d)  # (5.10)
            tau, _ = analytic_stance_torques(qp_snap, np.array([fx, fz_d]), self.torque_limit)
            if not finite(tau):
                tau = np.zeros(2)
            st.desired_grf_x = fx
        return tau, liftoff

    def _flight(self, t: float, snap: Snapshot) -> FloatArray:
        g, st = self.gains, self.status
        t_lo, angle_lo, length_lo, z_lo = self._lo
        vz = float(snap.com_vel[1])
        if self._rising and vz <= 0.0:  # apex: adapt the rocket rise to the command
            self._rising = False
            st.apex_height = float(snap.com[1]) - z_lo
            error = self.apex_target - st.apex_height
            self._rise_integral = min(max(self._rise_integral + g.apex_gain * error, 0.0), 0.6)
            self.rocket_rise = min(max(self._rise_integral + g.apex_kp * error, 0.0), 0.6)
        angle_td = foot_placement_angle(
            float(snap.com_vel[0]),
            self.speed_target,
            g.stance_time,
            g.leg_length_touchdown,
            g.raibert_gain,
            g.max_leg_angle,
            self._placement_bias,
        )
        z_td = touchdown_com_height(g.leg_length_touchdown, angle_td)
        tf = t - t_lo
        remaining = time_to_touchdown(float(snap.com[1]), vz, z_td, self.gravity)
        duration = tf + remaining if remaining is not None else max(g.flight_time, tf)
        # A series-elastic leg lags its swing: planned to end at the touch-down, it is still
        # swinging forward when the foot lands, and the impact slides (swing_lead).
        duration *= max(1.0 - g.swing_lead * abs(self.speed_target), MIN_SWING_SHARE)
        sigma = flight_sigma(tf, duration)
        st.sigma = sigma
        rate = math.pi / duration if sigma < math.pi else 0.0
        ref = swing_trajectory(
            sigma, rate, angle_lo, angle_td, length_lo, g.leg_length_touchdown, g.leg_retraction
        )
        st.desired_grf_x = st.desired_grf_z = st.desired_com_torque = 0.0
        st.qp_status = int(QPStatus.NOT_RUN)
        foot_z, foot_zdot = float(snap.foot[1]), float(snap.foot_vel[1])
        landing = g.landing_hold if g.landing_hold > 0.0 else 2.0 / g.rate  # [s]
        if foot_zdot < 0.0 and foot_z < -landing * foot_zdot and tf > g.min_phase_time:
            # Touch-down is due within two control periods (or landing_hold: a series-elastic
            # leg needs that long to reach them, else the swing's spring torques lift the
            # foot off again just after the impact): hold the torques that load the
            # pinned foot lightly and vertically just after the impact (the stance solve (5.1)
            # at the post-impact velocity of the impact map (3.43)), not the swing torques, so
            # the rest of the period after a mid-period impact does not push the foot sideways.
            J, M = snap.J_foot, snap.M
            Minv_Jt = np.linalg.solve(M, J.T)
            v_plus = snap.v - Minv_Jt @ np.linalg.solve(J @ Minv_Jt, J @ snap.v)
            after = self.dyn.snapshot(snap.q, v_plus)
            light = np.array([0.0, g.cone_ramp_force])
            tau, _ = analytic_stance_torques(after, light, self.torque_limit)
            if finite(tau):
                return tau
        if g.flight_joint_kp > 0.0:
            return self._flight_joint_pd(snap, ref)
        th, th_dot, length, l_dot = leg_polar_state(snap.leg, snap.leg_vel)
        angle_acc = (
            ref.angle_acc + g.K_thlP * (ref.angle - th) + g.K_thlD * (ref.angle_rate - th_dot)
        )
        length_acc = (
            ref.length_acc + g.K_lP * (ref.length - length) + g.K_lD * (ref.length_rate - l_dot)
        )
        acc = polar_leg_acceleration(snap.leg, snap.leg_vel, angle_acc, length_acc)
        return flight_torques(snap, acc, self.torque_limit, g.flight_damping)

    def _flight_ik(self, snap: Snapshot, target: FloatArray) -> FloatArray:
        """[hip, knee] placing the leg (foot - CoM) at `target` on the chosen knee branch."""
        q = snap.q.copy()
        sign = self._knee_sign
        if self._ik_prev is not None:
            q[[IDX_HIP, IDX_KNEE]] = self._ik_prev
        elif q[IDX_KNEE] * sign < 0.3:
            q[IDX_KNEE] = 0.8 * sign
        if self.dyn.backend == 'compiled':  # the same iteration in one compiled call
            self._ik_prev = self.dyn.leg_ik(q, np.asarray(target, dtype=float), sign)
            return self._ik_prev
        for _ in range(4):
            leg, J_leg = self.dyn.leg_kinematics(q)
            Jj = J_leg[:, [IDX_HIP, IDX_KNEE]]
            err = target - leg
            dq = np.linalg.solve(Jj.T @ Jj + 1e-4 * np.eye(2), Jj.T @ err)
            q[IDX_HIP] += dq[0]
            q[IDX_KNEE] += dq[1]
            if q[IDX_KNEE] * sign < 0.05:  # never across (or onto) the straight leg
                q[IDX_KNEE] = 0.05 * sign
            if float(np.hypot(*err)) < 1e-5:
                break
        self._ik_prev = q[[IDX_HIP, IDX_KNEE]].copy()
        return self._ik_prev

    def _flight_joint_pd(self, snap: Snapshot, ref: SwingPoint) -> FloatArray:
        """Joint PD to the IK of the swing reference (option `flight_joint_kp` > 0)."""
        g = self.gains
        length = min(ref.length, g.flight_ik_max_length)
        length_rate = ref.length_rate if ref.length < g.flight_ik_max_length else 0.0
        target, target_rate = leg_from_polar(ref.angle, ref.angle_rate, length, length_rate)
        qj_d = self._flight_ik(snap, target)
        J_r = snap.J_foot - snap.J_com
        Jj = J_r[:, [IDX_HIP, IDX_KNEE]]
        base = J_r[:, :3] @ snap.v[:3]
        vj_d = np.linalg.solve(Jj.T @ Jj + 1e-3 * np.eye(2), Jj.T @ (target_rate - base))
        qj = snap.q[[IDX_HIP, IDX_KNEE]]
        vj = snap.v[[IDX_HIP, IDX_KNEE]]
        tau = g.flight_joint_kp * (qj_d - qj) + g.flight_joint_kd * (vj_d - vj)
        return np.clip(tau, -self.torque_limit, self.torque_limit)
