"""Identification on the robot: the HypoSEAs loaded by the rigid body, and the links' inertia.

On a bench the joint's load is told (sysid.BenchLoad). On the robot it is the links: the joint
equation E3 of sysid becomes the joint rows of the rigid-body dynamics (3.4, Pinocchio),

    G_je tau_e - b_j thetadot_j = [Y(q, v, a) pi]_joint,

with Y the joint-torque regressor (Pinocchio's computeJointTorqueRegressor) and pi the links'
inertial parameters: per link the mass m, the first moments m c_x, m c_z in the link's frame
(origin at its foot-side joint for the torso, at its head-side joint for the thigh and the
shank; z along the link) and the inertia about the frame origin's axis normal to the plane,
I_o = I_c + m |c|^2. Both sides are linear in the unknowns, so the HypoSEA parameters of both
actuators and the twelve link parameters come out of one weighted least squares with the
electrical and rotor equations (E1, E2), which fix the scale through the voltage. It is solved
twice: the second time with E2 in stencil form (_rotor_terms), on the first solve's R_m and K_T,
which E1 gives and then no longer takes part (its sampled current biases L_m). b_r comes from a
third fit, of E2 on the current samples (_rotor_damping): in the stencil form its column
carries the back-EMF's electrical damping, 170 times larger on JIMI.

Which rows a sample gives depends on what else acts on the robot:
- hung in the harness (a flight longer than HARNESS_FLIGHT): the harness pulls on the torso
  with an unknown force, which enters only the base rows: the joint rows hold;
- in free flight: all five rows (the base rows with zero external force);
- in stance: the ground force at the foot is unknown: the rows are projected on the null space
  of the foot Jacobian, N^T (Y pi - S^T tau) = 0 with J_c N = 0 (three rows: the moments about
  the foot of everything above it, and the joint torques).
Samples near a touch-down or a lift-off (TRANSITION_GUARD) give no rigid-body row: the impact
is faster than the smoothing, which smears it over its neighbours.

The torso's parameters appear only in base rows: a harness record alone leaves them
unexcited; a hopping record identifies them. A parameter no row excites is held at its prior
and reported (RobotSysIdResult.unseparated). On the robot, the actuator's joint-side inertia
I_j turns with the link it drives and is inseparable from the link's inertia: it is lumped
into the link, and the prior I_j is kept.

State: the joint angles from the encoders (rotor and spring, 4.31), the base (hip position,
torso angle) from the Vicon body poses, each smoothed by the same zero-phase low-pass as the
regressor columns, the base at its own (lower) cut-off: differentiated twice, Vicon noise would
otherwise enter the regressor as errors-in-variables.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from itertools import pairwise
import math

import numpy as np
from numpy.typing import NDArray
import pinocchio as pin
from scipy.interpolate import CubicSpline
from scipy.optimize import minimize_scalar
from scipy.signal import sosfiltfilt

from jimi_description.model import IDX_HIP, IDX_KNEE, build_model
from jimi_description.params import ACTUATOR_NAMES, HypoSeaParams, LinkParams, RobotParams
from jimi_estimator.errors import EstimatorParameterError, IdentificationError
from jimi_estimator.finite_diff import uniform_central_derivative
from jimi_estimator.robot_record import RobotRecord
from jimi_estimator.sysid import (
    MAX_CUTOFF_SPREAD,
    MAX_RELATIVE_STD,
    MIN_TERM_SHARE,
    SysIdResult,
    actuator_signals,
    low_pass,
    separation_reasons,
    uniform_grid,
)

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

LINK_NAMES = ('body', 'thigh', 'shank')  # Pinocchio bodies 1, 2, 3 (model.py)
# per link, the regressor columns of a planar motion about -y: m, m c_x, m c_z, I_yy
_PIN_COLUMNS = (0, 1, 3, 6)
_WIDE_LINK = ('m', 'mc_x', 'mc_z', 'I_o')  # the regressor's, per link
LINK_THETA = ('mass', 'inertia')  # identified per link: m, I about the CoM
ACTUATOR_THETA = ('R_m', 'L_m', 'K_T', 'I_r', 'b_r', 'K_e', 'K_e_l_p', 'b_e', 'b_j')
HARNESS_FLIGHT = 1.0  # [s] a longer flight is the robot hung in its harness
TRANSITION_GUARD = 0.04  # [s] no rigid-body row this close to a touch-down or lift-off
CONTACT_HEIGHT = 0.01  # [m] foot below this: in stance
VOLTAGE_SHIFTS = tuple(
    float(s) for s in np.arange(-2.0, 2.01, 0.25)
)  # [samples] candidate voltage timings
BALLISTIC_GUARD = 0.02  # [s] of a flight's ends left out of its ballistic rows
RB_CUTOFF = 10.0  # [Hz] smoothing of the rigid-body rows (the Vicon noise, differentiated)
# A term under sysid.MIN_TERM_SHARE of its equation is still resolved when it outweighs the
# equation's unexplained part this many times (b_r in the stencil-form rotor equation: 1.7 %
# of it, the residual 0.2-0.3 %); the unexplained part is model error as well as noise, and
# a term under it can take that error up.
TERM_TO_RESIDUAL = 5.0
# Parameters needed within 10 % rather than 5 % (inductance, rotor and link inertias): their
# estimate may move twice sysid.MAX_CUTOFF_SPREAD with the smoothing cut-off.
LOOSER_SPREAD = ('L_m', 'I_r', 'inertia')
# the link parameters' own tolerance on their standard deviation (a link's inertia is a
# small term of the joint torque: its std is larger than an actuator constant's)
LINK_MAX_RELATIVE_STD = 0.05


@dataclass
class RobotSysIdResult:
    """Identified HypoSEA and link parameters, their standard deviations and their checks."""

    actuators: dict[str, dict[str, float]]  # name -> sysid.PHI-style estimates [SI]
    actuator_std: dict[str, dict[str, float]]
    links: dict[str, dict[str, float]]  # name -> mass, inertia (about the CoM), com, com_x
    link_std: dict[str, dict[str, float]]
    unseparated: dict[str, str]  # 'hip.K_e', 'body.mass', ... -> why it is not determined
    relative_residual: dict[str, float]  # per row group: RMS residual / RMS largest term
    rows: dict[str, int]  # per row group: how many rows the records gave
    phases: dict[str, float]  # seconds of harness, flight and stance rows
    # per actuator and record, the reported voltage's timing found (_voltage_shift) [samples]
    voltage_shift: dict[str, list[float]] = field(default_factory=dict)

    def actuator_result(self, name: str, prior: HypoSeaParams) -> SysIdResult:
        """One actuator's results in the bench identification's form (for its YAML writer)."""
        estimates = dict(self.actuators[name], I_j=prior.I_j)
        std = dict(self.actuator_std[name], I_j=0.0)
        prefix = f'{name}.'
        unseparated = {
            k.removeprefix(prefix): why
            for k, why in self.unseparated.items()
            if k.startswith(prefix)
        }
        return SysIdResult(
            estimates=estimates,
            std=std,
            prior=prior.parameter_vector(),
            residual_rms={},
            t=np.zeros(0),
            relative_residual={
                g: r for g, r in self.relative_residual.items() if g.endswith(f' {name}')
            },
            unseparated=unseparated,
        )

    def link_params(self, base: RobotParams, unseparated: bool = False) -> dict[str, LinkParams]:
        """The description's links with the identified mass, inertia and CoM.

        A value the records do not determine keeps the description's, unless `unseparated`.
        """
        out = {}
        for name in LINK_NAMES:
            link: LinkParams = getattr(base, name)
            est = self.links[name]

            def pick(
                key: str, prior: float, est: dict[str, float] = est, name: str = name
            ) -> float:
                ok = unseparated or f'{name}.{key}' not in self.unseparated
                return est[key] if ok else prior

            out[name] = LinkParams(
                pick('mass', link.mass), pick('inertia', link.inertia), link.a, link.b
            )
        return out


@dataclass(frozen=True)
class _RotorSignals:
    """One actuator's signals in one record, kept for the b_r fit (_rotor_damping)."""

    current: FloatArray  # the current samples on the uniform grid [A]
    rotor_velocity: FloatArray  # the rotor's, differenced, on the same grid [rad/s]
    dt: float  # [s] the grid's period
    sos: FloatArray  # the signals' low-pass
    margin: int  # [samples] dropped at each end by each smoothing stage
    smooth: dict[str, FloatArray]  # a_r, w_r, f1, f2, w_e: smoothed, both margins dropped


@dataclass
class _Rows:
    """Regression rows of one record: columns [hip ACTUATOR_THETA, knee ..., links]."""

    blocks: dict[str, tuple[list[FloatArray], list[FloatArray]]] = field(default_factory=dict)
    seconds: dict[str, float] = field(default_factory=dict)
    voltage_shift: dict[str, list[float]] = field(default_factory=dict)  # [samples] per record
    rotor: dict[str, list[_RotorSignals]] = field(default_factory=dict)  # per actuator, record

    def add(self, group: str, a: FloatArray, y: FloatArray) -> None:
        rows, ys = self.blocks.setdefault(group, ([], []))
        rows.append(a)
        ys.append(y)


def _theta_names() -> list[str]:
    names = [f'{a}.{p}' for a in ACTUATOR_NAMES for p in ACTUATOR_THETA]
    names += [f'{link}.{p}' for link in LINK_NAMES for p in LINK_THETA]
    return names


THETA_NAMES = tuple(_theta_names())
_N_ACT = len(ACTUATOR_THETA)
_LINK0 = len(ACTUATOR_NAMES) * _N_ACT
_N_WIDE = _LINK0 + 4 * len(LINK_NAMES)  # the rows' columns: actuators, then _WIDE_LINK


def _phases(foot_z: FloatArray, dt: float) -> tuple[BoolArray, BoolArray, BoolArray]:
    """Masks (harness, free, flight) of the samples: which rows hold (module docstring).

    harness: a flight longer than HARNESS_FLIGHT; free: every other sample (stance or
    flight: the rows projected on the foot's null space hold); flight: free flight farther
    than TRANSITION_GUARD from a touch-down or lift-off (the base rows hold).
    """
    stance = foot_z < CONTACT_HEIGHT
    n = stance.size
    harness = np.zeros(n, dtype=bool)
    flight = np.zeros(n, dtype=bool)
    edges = np.flatnonzero(np.diff(stance.astype(np.int8))) + 1
    bounds = np.concatenate([[0], edges, [n]])
    guard = round(TRANSITION_GUARD / dt)
    for k0, k1 in pairwise(bounds):
        if stance[k0]:
            continue
        if (k1 - k0) * dt > HARNESS_FLIGHT:
            harness[k0:k1] = True
            continue
        lo, hi = k0 + (guard if k0 > 0 else 0), k1 - (guard if k1 < n else 0)
        if hi > lo:
            flight[lo:hi] = True
    # the filtered rows mix a harness sample's neighbours: keep free rows clear of it too
    near_harness = np.convolve(harness, np.ones(2 * guard + 1), mode='same') > 0
    free = ~near_harness
    return harness, free, flight & free


def _smooth(y: FloatArray, sos: FloatArray, margin: int) -> FloatArray:
    out: FloatArray = sosfiltfilt(sos, y, axis=0)[margin:-margin]
    return out


def _shifted(y: FloatArray, shift: float) -> FloatArray:
    """The signal advanced by `shift` samples (linear interpolation; the ends held)."""
    k = np.arange(y.size, dtype=float)
    out: FloatArray = np.interp(k + shift, k, y)
    return out


def _voltage_shift(raw: dict[str, FloatArray], sos: FloatArray, margin: int) -> float:
    """The timing of the reported voltage that explains the electrical equation best.

    Boards report the duty applied before the sample or from it on (and a driver may stamp
    later than it samples): each is a shift of the voltage by a fraction of a period. E1
    (v = R i + L di/dt + K_T w_r) alone is solved for each candidate shift [samples]; the
    one with the smallest residual is taken.
    """
    A = np.column_stack([_smooth(raw[k], sos, margin) for k in ('i', 'di', 'w_r')])

    def residual(shift: float) -> float:
        y = _smooth(_shifted(raw['v'], shift), sos, margin)
        sol, *_ = np.linalg.lstsq(A, y, rcond=None)
        return float(np.mean((y - A @ sol) ** 2))

    coarse = min(VOLTAGE_SHIFTS, key=residual)
    fine = coarse + np.arange(-0.25, 0.2501, 0.025)  # L_m moves by R_m h per sample
    return float(min(fine, key=residual))


# The 4th-order central first difference (f_k-2 - 8 f_k-1 + 8 f_k+1 - f_k+2) / 12 h is exactly
# the mean of f' weighted -1, 7, 7, -1 (/ 12) over the periods [t_k-2, t_k-1) ... [t_k+1, t_k+2).
_PERIOD_WEIGHTS = np.array([-1.0, 7.0, 7.0, -1.0]) / 12.0
ROTOR_SHIFT_RANGE = 0.5  # [samples] searched either side of E1's timing


def _stencil_mean(per_period: FloatArray) -> FloatArray:
    """Per-period values averaged with the first difference's weights (matching D(theta_r)).

    per_period[k]: the value over [t_k, t_k+1), a held voltage or a period's mean current.
    """
    out: FloatArray = np.convolve(per_period, _PERIOD_WEIGHTS[::-1], mode='same')
    return out


def _rotor_columns(s: dict[str, FloatArray], G_er: float) -> FloatArray:
    """E2's columns besides the motor torque: I_r, b_r, then the spring's K_e, K_e l_p, b_e."""
    out: FloatArray = np.column_stack(
        [s['a_r'], s['w_r']] + [s[k] / G_er for k in ('f1', 'f2', 'w_e')]
    )
    return out


def _rotor_terms(
    v_period: FloatArray, raw: dict[str, FloatArray], R_m: float, K_T: float
) -> tuple[FloatArray, FloatArray]:
    """The rotor equation's drive, stencil-averaged: K_T <i> = y + L_m * l_col.

    A current sample is the current at t_k, but the rotor's velocity and acceleration from
    differences of its angle are means over the stencil's periods, and within a period the
    current moves by as much as its mean: L_m / R_m is about one period and the torque loop
    steps the voltage every period. E2 with the sampled current leaves ~1 % of the equation
    unexplained, which is 10-20 % of b_r. E1 integrated with the stencil's weights gives the
    matching mean exactly, R_m <i> = <v> - L_m D(i) - K_T D(theta_r), linear in L_m once
    K_T / R_m is known (E1 fixes both within 0.3 %).
    """
    g = K_T / R_m
    y: FloatArray = g * (_stencil_mean(v_period) - K_T * raw['w_r'])
    l_col: FloatArray = -g * raw['di']
    return y, l_col


def _rotor_shift(
    v_held: FloatArray,
    raw: dict[str, FloatArray],
    smooth: dict[str, FloatArray],
    l_col: FloatArray,
    R_m: float,
    K_T: float,
    around: float,
    sos: FloatArray,
    margin: int,
    G_er: float,
) -> float:
    """The voltage timing [samples] that explains the stencil-form rotor equation best.

    The stencil form is exact at the true timing only, and its residual grows fast on either
    side (0.1 sample off: 8 x), so the timing is found to 1e-4 sample, the rotor equation's
    own parameters fitted afresh for each candidate. l_col: the smoothed L_m column (it does
    not depend on the timing).
    """
    A = np.column_stack([-l_col, _rotor_columns(smooth, G_er)])

    def residual(shift: float) -> float:
        y, _l = _rotor_terms(_shifted(v_held, shift), raw, R_m, K_T)
        yf = _smooth(y, sos, margin)
        sol = np.linalg.lstsq(A, yf, rcond=None)[0]
        return float(np.mean((yf - A @ sol) ** 2))

    best = minimize_scalar(
        residual, bounds=(around - ROTOR_SHIFT_RANGE, around + ROTOR_SHIFT_RANGE),
        method='bounded', options={'xatol': 1e-4},
    )  # fmt: skip
    return float(best.x)


def _record_rows(
    record: RobotRecord,
    prior: RobotParams,
    cutoff: float,
    rb_cutoff: float,
    rows: _Rows,
    electrical: dict[str, tuple[float, float]] | None = None,
) -> None:
    """Append the rows of one record (module docstring) to `rows`.

    Two smoothing stages: the signals at `cutoff` [Hz] (E1, E2 and the state the regressor
    is evaluated at), and every rigid-body row, regressor and spring-torque columns alike,
    at `rb_cutoff` [Hz]: the twice-differentiated Vicon noise in the base acceleration is
    broadband, and the regressor is linear in the accelerations, so the second stage removes
    it from the columns while both sides of the equation see the same filter.
    """
    acts = record.actuators
    missing = [n for n in ACTUATOR_NAMES if n not in acts]
    if missing:
        raise IdentificationError(
            f'{record.source or "record"}: no state of actuator(s) {missing}; the robot '
            f'identification needs both {list(ACTUATOR_NAMES)}'
        )
    b = record.base
    start = max(float(b.t[0]), *(float(acts[n].t[0]) for n in ACTUATOR_NAMES))
    end = min(float(b.t[-1]), *(float(acts[n].t[-1]) for n in ACTUATOR_NAMES))
    grid = uniform_grid(acts[ACTUATOR_NAMES[0]].t, start, end)
    dt = float(grid[1] - grid[0])
    fs = 1.0 / dt
    margin = int(0.5 * fs)
    if grid.size < 4 * margin + 2000:
        raise IdentificationError(
            f'{record.source or "record"}: {grid.size} samples where the actuators and the '
            'Vicon overlap: need at least 4 s'
        )
    if not 0.0 < rb_cutoff <= cutoff < 0.45 * fs:
        raise EstimatorParameterError(
            f'cut-offs {rb_cutoff} Hz (rigid body) and {cutoff} Hz are out of range: allowed '
            f'0 < rigid body <= cutoff < {0.45 * fs:g} Hz'
        )
    sos, sos_rb = low_pass(cutoff, fs), low_pass(rb_cutoff, fs)
    sig, currents, velocities = {}, {}, {}
    for name in ACTUATOR_NAMES:
        a = acts[name]
        raw = actuator_signals(
            grid, a.t, a.rotor_angle, a.spring_deflection, a.motor_current,
            a.applied_voltage, prior.actuators[name],
        )  # fmt: skip
        currents[name], velocities[name] = raw['i'], raw['w_r']
        shift = _voltage_shift(raw, sos, margin)
        raw['v'] = _shifted(raw['v'], shift)
        v_held = raw.pop('v_period')
        sig[name] = {k: _smooth(v, sos, margin) for k, v in raw.items()}
        if electrical is not None:  # the rotor equation in stencil form (_rotor_terms)
            R_m, K_T = electrical[name]
            l_f = _smooth(_rotor_terms(v_held, raw, R_m, K_T)[1], sos, margin)
            shift = _rotor_shift(
                v_held, raw, sig[name], l_f, R_m, K_T, shift, sos, margin,
                prior.actuators[name].G_er,
            )  # fmt: skip
            y, _l = _rotor_terms(_shifted(v_held, shift), raw, R_m, K_T)
            sig[name]['rotor_y'], sig[name]['rotor_l'] = _smooth(y, sos, margin), l_f
        rows.voltage_shift.setdefault(name, []).append(shift)
    q_cols, v_cols, a_cols = [], [], []
    for y in (b.x_hip, b.z_hip, b.theta_body):
        yg = CubicSpline(b.t, y)(grid)
        q_cols.append(_smooth(yg, sos, margin))
        v_cols.append(_smooth(uniform_central_derivative(yg, dt, 1, 4), sos, margin))
        a_cols.append(_smooth(uniform_central_derivative(yg, dt, 2, 4), sos, margin))
    for name in ACTUATOR_NAMES:
        q_cols.append(sig[name]['th_j'])
        v_cols.append(sig[name]['w_j'])
        a_cols.append(sig[name]['a_j'])
    q, v, acc = np.column_stack(q_cols), np.column_stack(v_cols), np.column_stack(a_cols)
    n = q.shape[0]
    ncol = _N_WIDE
    inner = slice(margin, n - margin)  # the second stage's edges are dropped too

    # E1, E2 of each actuator: every sample
    for k, name in enumerate(ACTUATOR_NAMES):
        s, p = {key: val[inner] for key, val in sig[name].items()}, prior.actuators[name]
        kept = {key: s[key] for key in ('a_r', 'w_r', 'f1', 'f2', 'w_e')}
        rows.rotor.setdefault(name, []).append(
            _RotorSignals(currents[name], velocities[name], dt, sos, margin, kept)
        )
        m = s['v'].size
        c0 = k * _N_ACT
        a1 = np.zeros((m, ncol))
        a1[:, c0 + 0], a1[:, c0 + 1], a1[:, c0 + 2] = s['i'], s['di'], s['w_r']
        if electrical is None:  # else E1 gave its R_m, K_T; its L_m is biased (_rotor_terms)
            rows.add(f'electrical {name}', a1, s['v'])
        a2 = np.zeros((m, ncol))
        a2[:, c0 + 3], a2[:, c0 + 4] = -s['a_r'], -s['w_r']
        a2[:, c0 + 5] = -s['f1'] / p.G_er
        a2[:, c0 + 6] = -s['f2'] / p.G_er
        a2[:, c0 + 7] = -s['w_e'] / p.G_er
        if 'rotor_y' in s:  # -K_T <i> = -y - L_m l_col
            a2[:, c0 + 1] = s['rotor_l']
            rows.add(f'rotor {name}', a2, -s['rotor_y'])
        else:
            a2[:, c0 + 2] = s['i']
            rows.add(f'rotor {name}', a2, np.zeros(m))

    # rigid-body rows Y pi - S^T tau = (external), per sample: 5 x ncol
    full = np.zeros((n, 5, ncol))
    for k, (name, row) in enumerate(zip(ACTUATOR_NAMES, (IDX_HIP, IDX_KNEE), strict=True)):
        s, p = sig[name], prior.actuators[name]
        c0 = k * _N_ACT
        full[:, row, c0 + 5] = -p.G_je * s['f1']
        full[:, row, c0 + 6] = -p.G_je * s['f2']
        full[:, row, c0 + 7] = -p.G_je * s['w_e']
        full[:, row, c0 + 8] = s['w_j']  # + b_j thetadot_j on the load side
    jm = build_model(prior)
    model, data = jm.model, jm.new_data()
    pin_cols = [10 * j + c for j in range(len(LINK_NAMES)) for c in _PIN_COLUMNS]
    foot_z = np.empty(n)
    projected = np.empty((n, 3, ncol))
    # M p_com = sum_i (m_i p_i + R_i m c_i): the link frames' placements, per sample
    frames = np.empty((n, len(LINK_NAMES), 2, 3))  # [p, R col x, R col z] (x, z)
    for k in range(n):
        Y = pin.computeJointTorqueRegressor(model, data, q[k], v[k], acc[k])
        full[k, :, _LINK0:] = Y[:, pin_cols]
        pin.computeJointJacobians(model, data, q[k])  # also the placements
        pin.updateFramePlacements(model, data)
        for j in range(len(LINK_NAMES)):
            o = data.oMi[j + 1]
            frames[k, j, :, 0] = o.translation[[0, 2]]
            frames[k, j, :, 1] = o.rotation[[0, 2], 0]
            frames[k, j, :, 2] = o.rotation[[0, 2], 2]
        foot_z[k] = data.oMf[jm.foot_frame].translation[2]
        J = pin.getFrameJacobian(model, data, jm.foot_frame, pin.LOCAL_WORLD_ALIGNED)
        # N = [-B; I_3] with J_c = [I_2 | B] spans J_c's null space: rows N^T (Y pi - S^T tau)
        projected[k] = full[k, 2:, :] - J[[0, 2], 2:].T @ full[k, :2, :]
    harness, free, flight = _phases(foot_z[inner], dt)
    full_f = _smooth(full, sos_rb, margin)
    projected_f = _smooth(projected, sos_rb, margin)
    labels = ('x', 'z', 'pitch', 'hip', 'knee')
    for r in (IDX_HIP, IDX_KNEE):
        if harness.any():
            rows.add(f'joint {labels[r]}', full_f[harness, r, :], np.zeros(int(harness.sum())))
    if free.any():
        for j, label in enumerate(
            ('about the foot: pitch', 'about the foot: hip', 'about the foot: knee')
        ):
            rows.add(label, projected_f[free, j, :], np.zeros(int(free.sum())))
    _ballistic_rows(frames[inner], foot_z[inner], dt, -float(model.gravity.linear[2]), rows)
    stance = free & (foot_z[inner] < CONTACT_HEIGHT)
    for label, mask in (('harness', harness), ('flight', flight), ('stance', stance)):
        rows.seconds[label] = rows.seconds.get(label, 0.0) + float(mask.sum()) * dt


def _ballistic_rows(
    frames: FloatArray, foot_z: FloatArray, dt: float, g: float, rows: _Rows
) -> None:
    """Rows of the free flights: the CoM flies a parabola (no differentiation: positions).

    M p_com(t) = sum_i (m_i p_i(t) + R_i(t) m c_i) = P0 + V0 t - M g t^2 / 2 e_z, linear in
    the links' masses and first moments and in the flight's unknown P0, V0, which are
    eliminated by removing each column's linear trend over the flight. These rows tell the
    link masses apart: in stance and in the harness a link's mass merges with its
    neighbour's first moment (the regrouping of a fixed-base chain's parameters).
    """
    airborne = foot_z >= CONTACT_HEIGHT
    edges = np.flatnonzero(np.diff(airborne.astype(np.int8))) + 1
    bounds = np.concatenate([[0], edges, [airborne.size]])
    guard = round(BALLISTIC_GUARD / dt)
    ncol = _N_WIDE
    for k0, k1 in pairwise(bounds):
        if not airborne[k0] or k0 == 0 or k1 == airborne.size:
            continue  # stance, or a flight the record does not hold whole
        if (k1 - k0) * dt > HARNESS_FLIGHT:
            continue
        lo, hi = k0 + guard, k1 - guard
        if hi - lo < 20:
            continue
        tau = (np.arange(lo, hi) - lo) * dt
        f = frames[lo:hi]
        for axis, label in ((0, 'x'), (1, 'z')):
            a = np.zeros((hi - lo, ncol))
            for j in range(len(LINK_NAMES)):
                c = _LINK0 + 4 * j
                lift = 0.5 * g * tau**2 if axis == 1 else 0.0
                a[:, c] = f[:, j, axis, 0] + lift  # m
                a[:, c + 1] = f[:, j, axis, 1]  # m c_x
                a[:, c + 2] = f[:, j, axis, 2]  # m c_z
            trend = np.column_stack([np.ones_like(tau), tau])
            a -= trend @ np.linalg.lstsq(trend, a, rcond=None)[0]
            rows.add(f'ballistic {label}', a, np.zeros(hi - lo))


def _link_com(prior: RobotParams, name: str) -> float:
    """The CoM's coordinate along a link's frame z axis [m] (the description's geometry)."""
    link: LinkParams = getattr(prior, name)
    return link.a if name == 'body' else -link.b


def _link_map(prior: RobotParams) -> FloatArray:
    """(12 x 6): the regressor's (m, m c_x, m c_z, I_o) per link from (m, I_c) per link.

    The CoM sits where the description puts it: the records alone cannot tell a mass at a
    joint from the neighbour link's (module docstring), so m c = m c_prior, I_o = I_c + m c^2.
    """
    out = np.zeros((4 * len(LINK_NAMES), 2 * len(LINK_NAMES)))
    for j, name in enumerate(LINK_NAMES):
        c = _link_com(prior, name)
        out[4 * j + 0, 2 * j] = 1.0
        out[4 * j + 2, 2 * j] = c
        out[4 * j + 3, 2 * j] = c * c
        out[4 * j + 3, 2 * j + 1] = 1.0
    return out


def _prior_theta(prior: RobotParams) -> FloatArray:
    """The prior's values of THETA_NAMES (the scale of each column)."""
    values = []
    for name in ACTUATOR_NAMES:
        p = prior.actuators[name]
        values += [p.R_m, p.L_m, p.K_T, p.I_r, p.b_r, p.K_e, p.K_e * p.l_p, p.b_e, p.b_j]
    for name in LINK_NAMES:
        link: LinkParams = getattr(prior, name)
        values += [link.mass, link.inertia]
    return np.array(values)


def _column_scale(prior: RobotParams) -> FloatArray:
    theta = _prior_theta(prior)
    floors = []
    for name in ACTUATOR_NAMES:
        p = prior.actuators[name]
        floors += [0, 0, 0, 0, 1e-5, 0, 1e-3 * p.K_e, 1e-4, 1e-3]
    floors += [0.0] * (2 * len(LINK_NAMES))
    return np.maximum(np.abs(theta), np.array(floors, dtype=float))


@dataclass
class _Solve:
    theta: FloatArray
    cov: FloatArray
    relative: dict[str, float]
    share: dict[str, float]  # per parameter: its term's largest share of an equation
    share_residual: dict[str, float]  # ... and that equation's relative residual
    fixed: dict[str, str]
    counts: dict[str, int]


def _solve(
    rows: _Rows,
    prior: RobotParams,
    cutoff_factor: float,
    iterations: int = 3,
    held: dict[str, float] | None = None,
) -> _Solve:
    """Iterated weighted least squares over the row groups; unexcited columns held at prior."""
    link_map = _link_map(prior)
    groups = []
    for g, (blocks, ys) in rows.blocks.items():
        wide = np.vstack(blocks)
        groups.append(
            (g, np.hstack([wide[:, :_LINK0], wide[:, _LINK0:] @ link_map]), np.concatenate(ys))
        )
    scale = _column_scale(prior)
    prior_theta = _prior_theta(prior)
    ncol = len(THETA_NAMES)
    free = np.ones(ncol, dtype=bool)
    for key, value in (held or {}).items():
        j = THETA_NAMES.index(key)
        prior_theta[j], free[j] = value, False
    # first pass: every group weighs the same (rows in V, N m, kg m: no common unit)
    weights = {
        g: 1.0 / max(float(np.mean(np.sum((a * scale) ** 2, axis=1))), 1e-30)
        for g, a, _y in groups
    }
    fixed: dict[str, str] = {}
    theta = prior_theta.copy()
    cov = np.zeros((ncol, ncol))
    for it in range(max(1, iterations)):
        A = np.vstack([a * scale * math.sqrt(weights[g]) for g, a, _y in groups])
        y = np.concatenate([yy * math.sqrt(weights[g]) for g, _a, yy in groups])
        if it == 0:  # columns the rows do not excite: hold them at the prior
            while True:
                _u, sv, vt = np.linalg.svd(A[:, free], full_matrices=False)
                if sv[-1] > 1e-6 * sv[0]:
                    break
                j = np.flatnonzero(free)[int(np.argmax(np.abs(vt[-1])))]
                free[j] = False
                fixed[THETA_NAMES[j]] = 'no row of these records excites it'
        known = A[:, ~free] @ (prior_theta[~free] / scale[~free])
        sol, *_ = np.linalg.lstsq(A[:, free], y - known, rcond=None)
        theta = prior_theta.copy()
        theta[free] = sol * scale[free]
        AtA = A[:, free].T @ A[:, free]
        cov = np.zeros((ncol, ncol))
        sub = np.linalg.inv(AtA) * np.outer(scale[free], scale[free])
        cov[np.ix_(free, free)] = sub * cutoff_factor
        weights = {
            g: 1.0 / max(float(np.mean((yy - a @ theta) ** 2)), 1e-30) for g, a, yy in groups
        }
    relative, share = {}, dict.fromkeys(THETA_NAMES, 0.0)
    share_residual = dict.fromkeys(THETA_NAMES, 0.0)
    for g, a, yy in groups:
        terms = np.sqrt(np.mean((a * theta) ** 2, axis=0))
        largest = max(float(terms.max()), float(np.sqrt(np.mean(yy**2))), 1e-12)
        relative[g] = float(np.sqrt(np.mean((yy - a @ theta) ** 2))) / largest
        for j, name in enumerate(THETA_NAMES):
            if float(terms[j]) / largest > share[name]:
                share[name], share_residual[name] = float(terms[j]) / largest, relative[g]
    counts = {g: int(a.shape[0]) for g, a, _y in groups}
    return _Solve(theta, cov, relative, share, share_residual, fixed, counts)


def _with_held(sol: _Solve, first: _Solve, held: list[str]) -> _Solve:
    """`sol` with the held parameters' variance, share and E1 residual from `first`."""
    idx = [THETA_NAMES.index(k) for k in held]
    cov = sol.cov.copy()
    cov[np.ix_(idx, idx)] = first.cov[np.ix_(idx, idx)]
    share, residual = dict(sol.share), dict(sol.share_residual)
    for k in held:
        share[k], residual[k] = first.share[k], first.share_residual[k]
    electrical = {g: v for g, v in first.relative.items() if g.startswith('electrical')}
    counts = {g: v for g, v in first.counts.items() if g.startswith('electrical')}
    return replace(
        sol,
        cov=cov,
        share=share,
        share_residual=residual,
        relative=electrical | sol.relative,
        counts=counts | sol.counts,
    )


def _period_mean_current(
    current: FloatArray, tau: float, h: float, drift: FloatArray
) -> FloatArray:
    """The mean current over each period [t_k, t_k+1) from its samples at both ends [A].

    Under the voltage held over the period the winding obeys tau di/dt + i = c - beta t, with
    tau = L_m / R_m [s] and beta = K_T thetaddot_r / R_m [A/s] the back-EMF's drift (`drift`,
    per period): within 1 ms the rotor's speed moves the back-EMF by as much as a quarter of
    R_m i. So i = c + tau beta - beta t + C exp(-t / tau); its samples at both ends fix c and
    C, and the period's mean is i_k - beta h / 2 - C (1 - tau (1 - a) / h), a = exp(-h / tau).
    On an exact simulation the stencil of these means balances the rotor equation to 1e-5
    (without the drift: 3e-3, as the sampled current does).
    """
    a = math.exp(-h / tau)
    out = np.empty_like(current)
    i0, i1, beta = current[:-1], current[1:], drift[:-1]
    c = (i0 - i1 - beta * h) / (1.0 - a)
    out[:-1] = i0 - 0.5 * beta * h - c * (1.0 - tau * (1.0 - a) / h)
    out[-1] = out[-2]
    return out


@dataclass(frozen=True)
class _Damping:
    """b_r of one actuator from E2 on the current samples (_rotor_damping)."""

    b_r: float  # [N m s/rad]
    std: float  # [N m s/rad]
    share: float  # b_r's term over the equation's largest term (rms) [-]
    residual: float  # the equation's unexplained part, relative as share [-]


def _rotor_damping(
    signals: Sequence[_RotorSignals], G_er: float, est: dict[str, float], name: str,
    cutoff_factor: float,
) -> _Damping:  # fmt: skip
    """b_r from the rotor equation on the current samples, K_T and L_m / R_m held at `est`.

    E2, K_T <i> = I_r thetaddot_r + b_r thetadot_r + tau_e / G_er, with <i> the stencil-mean
    current put together from the current samples (_period_mean_current). In the stencil
    form the voltage stands for <i>, and its back-EMF K_T thetadot_r lays the electrical
    damping K_T^2 / R_m (170 b_r on JIMI) on b_r's column: a K_T error of 0.03 % moved b_r by
    5-7 %. Here the motor torque K_T <i> is the whole left side, so a K_T error scales b_r by
    itself and no more (K_T / R_m enters only the back-EMF's drift, an acceleration term).
    I_r and the spring's terms are fitted beside b_r and dropped: the second solve has them.
    """
    K_T, R_m = est[f'{name}.K_T'], est[f'{name}.R_m']
    tau = est[f'{name}.L_m'] / R_m
    cols, ys = [], []
    for sig in signals:
        drift = np.zeros_like(sig.rotor_velocity)
        drift[:-1] = (K_T / R_m) * np.diff(sig.rotor_velocity) / sig.dt
        mean = _stencil_mean(_period_mean_current(sig.current, tau, sig.dt, drift))
        ys.append(K_T * _smooth(mean, sig.sos, sig.margin)[sig.margin : -sig.margin])
        cols.append(_rotor_columns(sig.smooth, G_er))
    A, y = np.vstack(cols), np.concatenate(ys)
    scale = np.maximum(np.sqrt(np.mean(A**2, axis=0)), 1e-30)
    sol, *_ = np.linalg.lstsq(A / scale, y, rcond=None)
    coef = sol / scale
    res = y - A @ coef
    cov = np.linalg.inv((A / scale).T @ (A / scale)) * float(res @ res) / res.size
    terms = np.sqrt(np.mean((A * coef) ** 2, axis=0))
    largest = max(float(terms.max()), float(np.sqrt(np.mean(y**2))), 1e-30)
    j = 1  # b_r's column (_rotor_columns)
    return _Damping(
        b_r=float(coef[j]),
        std=math.sqrt(float(cov[j, j]) * cutoff_factor) / scale[j],
        share=float(terms[j]) / largest,
        residual=float(np.sqrt(np.mean(res**2))) / largest,
    )


def _with_damping(sol: _Solve, damping: dict[str, _Damping]) -> _Solve:
    """`sol` with each actuator's b_r, its variance (uncorrelated), share and residual."""
    theta, cov = sol.theta.copy(), sol.cov.copy()
    share, residual = dict(sol.share), dict(sol.share_residual)
    for name, d in damping.items():
        key = f'{name}.b_r'
        j = THETA_NAMES.index(key)
        theta[j] = d.b_r
        cov[j, :], cov[:, j] = 0.0, 0.0
        cov[j, j] = d.std**2
        share[key], residual[key] = d.share, d.residual
    return replace(sol, theta=theta, cov=cov, share=share, share_residual=residual)


def _physical(
    sol: _Solve,
) -> tuple[
    dict[str, dict[str, float]],
    dict[str, dict[str, float]],
    dict[str, dict[str, float]],
    dict[str, dict[str, float]],
    dict[str, tuple[float, str]],
]:
    """Actuator and link estimates with standard deviations (delta method)."""
    est = dict(zip(THETA_NAMES, sol.theta, strict=True))
    idx = {n: i for i, n in enumerate(THETA_NAMES)}
    cov = sol.cov

    def var(grad: dict[str, float]) -> float:
        keys = list(grad)
        g = np.array([grad[k] for k in keys])
        ii = [idx[k] for k in keys]
        return float(max(g @ cov[np.ix_(ii, ii)] @ g, 0.0))

    acts: dict[str, dict[str, float]] = {}
    act_std: dict[str, dict[str, float]] = {}
    for name in ACTUATOR_NAMES:
        e = {p: float(est[f'{name}.{p}']) for p in ACTUATOR_THETA}
        s = {p: math.sqrt(var({f'{name}.{p}': 1.0})) for p in ACTUATOR_THETA}
        K_e, Kl = e['K_e'], e.pop('K_e_l_p')
        s.pop('K_e_l_p')
        e['l_p'] = Kl / K_e if K_e else math.nan
        s['l_p'] = (
            math.sqrt(var({f'{name}.K_e_l_p': 1.0 / K_e, f'{name}.K_e': -Kl / K_e**2}))
            if K_e
            else math.inf
        )
        acts[name], act_std[name] = e, s
    links = {n: {p: float(est[f'{n}.{p}']) for p in LINK_THETA} for n in LINK_NAMES}
    link_std = {n: {p: math.sqrt(var({f'{n}.{p}': 1.0})) for p in LINK_THETA} for n in LINK_NAMES}
    return acts, act_std, links, link_std, _correlations(cov)


def _correlations(cov: FloatArray) -> dict[str, tuple[float, str]]:
    d = np.sqrt(np.maximum(np.diag(cov), 0.0))
    out = {}
    for j, name in enumerate(THETA_NAMES):
        if d[j] == 0.0:
            continue
        rho = cov[j] / np.where(d > 0, d * d[j], np.inf)
        rho[j] = 0.0
        if name.endswith('.K_e_l_p'):  # l_p's own factor
            rho[THETA_NAMES.index(name.replace('K_e_l_p', 'K_e'))] = 0.0
        i = int(np.argmax(np.abs(rho)))
        out[name] = (float(abs(rho[i])), THETA_NAMES[i])
    return out


# the regression columns each reported parameter rests on
_ACT_COLUMNS = {p: (p,) for p in ACTUATOR_THETA if p != 'K_e_l_p'} | {'l_p': ('K_e', 'K_e_l_p')}
_LINK_COLUMNS = {'mass': ('mass',), 'inertia': ('inertia',)}


def identify_robot(
    records: Sequence[RobotRecord],
    prior: RobotParams,
    cutoff: float = 30.0,
    rb_cutoff: float = RB_CUTOFF,
    robustness: bool = True,
) -> RobotSysIdResult:
    """Identify both HypoSEAs and the three links from records of the robot (module doc).

    `robustness`: also solve at 2/3 and 1.5 x the cut-offs, for the spread of the estimates.
    """
    if not records:
        raise IdentificationError('no record to identify from')
    for name in ACTUATOR_NAMES:
        if name not in prior.actuators:
            raise IdentificationError(f'the prior description has no actuator {name!r}')

    def solve(factor: float) -> tuple[_Solve, _Rows]:
        fs = 1.0 / float(np.median(np.diff(records[0].actuators[ACTUATOR_NAMES[0]].t)))
        cut, rb_cut = cutoff * factor, min(rb_cutoff * factor, cutoff * factor)
        rows = _Rows()
        for rec in records:
            _record_rows(rec, prior, cut, rb_cut, rows)
        first = _solve(rows, prior, fs / (2.0 * cut))
        # second pass: the rotor equation in stencil form on E1's R_m and K_T (_rotor_terms)
        est = dict(zip(THETA_NAMES, first.theta, strict=True))
        electrical = {n: (est[f'{n}.R_m'], est[f'{n}.K_T']) for n in ACTUATOR_NAMES}
        rows = _Rows()
        for rec in records:
            _record_rows(rec, prior, cut, rb_cut, rows, electrical)
        held = [f'{n}.{k}' for n in ACTUATOR_NAMES for k in ('R_m', 'K_T')]
        sol = _with_held(
            _solve(rows, prior, fs / (2.0 * cut), held={k: est[k] for k in held}), first, held
        )
        # third: b_r on the current samples, the rest held at the second solve's values
        est = dict(zip(THETA_NAMES, sol.theta, strict=True))
        damping = {
            n: _rotor_damping(rows.rotor[n], prior.actuators[n].G_er, est, n, fs / (2.0 * cut))
            for n in ACTUATOR_NAMES
        }
        return _with_damping(sol, damping), rows

    sol, rows = solve(1.0)
    acts, act_std, links, link_std, correlation = _physical(sol)
    for name, e in acts.items():
        for k in ('R_m', 'K_T', 'K_e'):
            if e[k] <= 0.0:
                raise IdentificationError(
                    f'{name}: identified {k} = {e[k]:g} is not positive: the records do not '
                    'excite the actuator (harness excitation: sysid_exciter)'
                )
    spread: dict[str, float] = {}
    if robustness:
        others = []
        for factor in (2.0 / 3.0, 1.5):
            try:
                o_sol, _ = solve(factor)
                o_acts, _, o_links, _, _ = _physical(o_sol)
                others.append((o_acts, o_links))
            except (IdentificationError, EstimatorParameterError):
                continue
        for group, table in (('act', acts), ('link', links)):
            for owner, values in table.items():
                for k, v in values.items():
                    alt = [o[0 if group == 'act' else 1][owner][k] for o in others]
                    span = max([v, *alt]) - min([v, *alt])
                    spread[f'{owner}.{k}'] = span / abs(v) if v else math.inf
    unseparated: dict[str, str] = {}

    def check(
        owner: str, key: str, value: float, std: float, columns: tuple[str, ...], max_std: float
    ) -> None:
        spread_limit = MAX_CUTOFF_SPREAD * (2.0 if key in LOOSER_SPREAD else 1.0)
        label = f'{owner}.{key}'
        reasons = []
        if value <= 0.0 and key in ('L_m', 'I_r', 'mass', 'inertia'):
            reasons.append(f'{value:.3g} is not physical')
        cols = [f'{owner}.{c}' for c in columns]
        held = [c for c in cols if c in sol.fixed]
        if held:
            reasons.append(f'{", ".join(held)}: {sol.fixed[held[0]]}')
        else:
            weakest = min(cols, key=lambda c: sol.share[c])
            reasons += separation_reasons(
                value,
                std,
                sol.share[weakest],
                spread.get(label, 0.0),
                max(correlation.get(c, (0.0, '')) for c in cols),
                max_std,
                min_share=min(MIN_TERM_SHARE, TERM_TO_RESIDUAL * sol.share_residual[weakest]),
                max_spread=spread_limit,
            )
        if reasons:
            unseparated[label] = '; '.join(reasons)

    for name in ACTUATOR_NAMES:
        for key, cols in _ACT_COLUMNS.items():
            check(name, key, acts[name][key], act_std[name][key], cols, MAX_RELATIVE_STD)
        unseparated[f'{name}.I_j'] = 'turns with its link: lumped into the link inertia'
    for name in LINK_NAMES:
        for key, cols in _LINK_COLUMNS.items():
            check(name, key, links[name][key], link_std[name][key], cols, LINK_MAX_RELATIVE_STD)
    for name in ACTUATOR_NAMES:
        for k in ('b_r', 'b_e', 'b_j', 'l_p'):
            acts[name][k] = max(acts[name][k], 0.0)  # a tiny negative friction is noise
    return RobotSysIdResult(
        actuators=acts,
        actuator_std=act_std,
        links=links,
        link_std=link_std,
        unseparated=unseparated,
        relative_residual=sol.relative,
        rows=sol.counts,
        phases=dict(rows.seconds),
        voltage_shift=rows.voltage_shift,
    )
