"""Offline HypoSEA system identification (thesis 6.2.4, 6.5-6.6): batch weighted least squares.

The three port equations of the model are linear in the parameters once the spring law (4.4)
is split as tau_ee = K_e f1(theta_e) + (K_e l_p) f2(theta_e), f1 = 4 r^2 sin(1 - cos),
f2 = 2 r sin:

    E1 electrical  v_a       = R_m i_m + L_m di_m/dt + K_T thetadot_r                   (6.41)
    E2 rotor       0         = K_T i_m - I_r thetaddot_r - b_r thetadot_r - tau_e / G_er  (6.48)
    E3 joint       tau_known = G_je tau_e - I_j thetaddot_j - b_j thetadot_j              (6.52)

with tau_e = K_e f1 + (K_e l_p) f2 + b_e thetadot_e and tau_known the known bench load
(tau_ext = I_L thetaddot_j + m g l sin theta_j, 6.2.1: "the external torque due to gravity ...
assumed perfectly known"). E2 alone is homogeneous; E1 fixes the scale through K_T.

Derivatives: central differences on the actual (irregular) stamps (Table 6.3, 6.4.6). Smoothing:
every regressor column and target is passed through the same zero-phase low-pass filter on a
uniform grid; a linear time-invariant filter commutes with the (linear-in-signals) equations, so
they stay exact while the differentiated quantization noise, which would bias the estimates as
errors-in-variables, is removed. Weighting: feasible generalized least squares, iterated: each
equation is weighted by the inverse variance of its own residual (maximum likelihood for
Gaussian equation errors; the power-domain weighting of 6.2.4 is the same up to a constant per
equation). Standard deviations are corrected for the filter's correlation (effective samples
n 2 f_c / f_s).
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math

import numpy as np
from numpy.typing import NDArray
from scipy.interpolate import CubicSpline
from scipy.signal import butter, sosfiltfilt

from jimi_description.params import HypoSeaParams
from jimi_estimator.errors import EstimatorParameterError, IdentificationError, check_range
from jimi_estimator.finite_diff import uniform_central_derivative
from jimi_estimator.phs import with_parameters

FloatArray = NDArray[np.float64]
# A parameter the record does not determine ("unseparated"): its standard deviation is over
# MAX_RELATIVE_STD of the estimate, or the estimate moves by over MAX_CUTOFF_SPREAD when the
# smoothing cut-off goes to 2/3 or 1.5 x (the errors-in-variables bias of differentiated noise
# depends on it; a variance does not show it), or its estimate correlates over MAX_CORRELATION
# with another's (the record cannot tell them apart: e.g. K_e and K_e l_p with small spring
# deflections, where f1 ~ theta_e^3 is hidden in f2 ~ theta_e; the dampers b_r, b_e, b_j with
# thetadot_r = G_er (G_je thetadot_j + thetadot_e)), or its term weighs under MIN_TERM_SHARE
# of the largest term of its equation (the excitation it lacks: L_m di/dt beside R_m i, the
# cubic spring term K_e f1 at small deflections). On 16 simulated 12 s bench records of random
# parameters (+-30 % off the prior) and pendulums, 72 of the 73 estimates these rules passed
# were within 5 % of the truth (one b_j at +11 %); 2 records whose spring deflected only 53 and
# 159 mrad were refused (K_e came out negative).
MIN_TERM_SHARE = 0.03
MAX_RELATIVE_STD = 0.025
MAX_CUTOFF_SPREAD = 0.02
MAX_CORRELATION = 0.95
THETA_NAMES = ('R_m', 'L_m', 'K_T', 'I_r', 'b_r', 'K_e', 'K_e_l_p', 'b_e', 'I_j', 'b_j')
EQUATIONS = ('electrical', 'rotor', 'joint')


@dataclass(frozen=True)
class BenchLoad:
    """Known joint-side load of the identification bench."""

    inertia: float = 0.0  # I_L [kg m^2]
    mgl: float = 0.0  # gravity moment m g l [N m], tau = mgl sin(theta_j)

    def __post_init__(self) -> None:
        """Validate."""
        check_range('load_inertia', self.inertia, 0.0, 100.0)
        check_range('load_mgl', self.mgl, 0.0, 1000.0)


@dataclass
class SysIdResult:
    """Identified parameters with standard deviations and the residuals of each equation."""

    estimates: dict[str, float]  # PHI_NAMES values [SI]
    std: dict[str, float]  # their standard deviations [SI]
    prior: dict[str, float]  # the values the bag was analysed with (YAML) [SI]
    residual_rms: dict[str, float]  # per equation, in its unit (V, N m, N m)
    t: FloatArray  # grid [s]
    residuals: dict[str, FloatArray] = field(default_factory=dict)
    samples: int = 0
    lost: int = 0
    relative_residual: dict[str, float] = field(default_factory=dict)  # RMS residual / RMS term
    correlation: dict[str, tuple[float, str]] = field(default_factory=dict)  # max |rho|, with
    cutoff_spread: dict[str, float] = field(default_factory=dict)  # (max - min) / estimate
    unseparated: dict[str, str] = field(default_factory=dict)  # parameter -> why

    def poor_fits(self, limit: float = 0.1) -> list[str]:
        """Equations whose residual RMS exceeds `limit` of their largest term's RMS.

        Such an equation is not explained by the model (an unknown bench load, a wrong gear
        ratio): the estimates are then not to be trusted.
        """
        return [e for e, r in self.relative_residual.items() if r > limit]

    def params(self, base: HypoSeaParams, unseparated: bool = False) -> HypoSeaParams:
        """The base parameters with the identified values.

        A value the record does not separate keeps the base's, unless `unseparated`.
        """
        keep = {
            k: v for k, v in self.estimates.items() if unseparated or k not in self.unseparated
        }
        return with_parameters(base, keep)


def actuator_signals(
    grid: FloatArray,
    t: FloatArray,
    theta_r: FloatArray,
    theta_e: FloatArray,
    current: FloatArray,
    voltage: FloatArray,
    p: HypoSeaParams,
) -> dict[str, FloatArray]:
    """One actuator's signals on the uniform grid and their central differences (Table 6.3).

    Lost samples are filled by a cubic spline through the received stamps before
    differencing: irregular stencils (central_derivative) amplify the encoder quantization in
    bursts at every gap, broadband noise that survives the low-pass and biases the
    regression as errors-in-variables (measured on the acceptance data: I_r -32 % instead of
    -1.5 %). The voltage is a PWM hold, so a lost sample keeps the previous value.
    """
    h = float(grid[1] - grid[0])

    def fill(y: FloatArray) -> FloatArray:
        out: FloatArray = CubicSpline(t, y)(grid)
        return out

    th_r, th_e, i = fill(theta_r), fill(theta_e), fill(current)
    hold = np.clip(np.searchsorted(t, grid + 1e-9, side='right') - 1, 0, t.size - 1)
    held = voltage[hold]
    # The duty of sample k is applied over [t_k, t_k+1): as a band-limited signal it is
    # delayed by half a period, so its value at t_k is the mean of samples k-1 and k.
    v = held.copy()
    v[1:] = 0.5 * (held[1:] + held[:-1])
    th_j = (th_r / p.G_er - th_e) / p.G_je
    two_r = 2.0 * p.r
    sn = np.sin(th_e)
    return {
        'v': v,
        'v_period': held,  # the voltage over [t_k, t_k+1) [V]
        'i': i,
        'di': uniform_central_derivative(i, h, 1, 4),
        'w_r': uniform_central_derivative(th_r, h, 1, 4),
        'a_r': uniform_central_derivative(th_r, h, 2, 4),
        'th_j': th_j,
        'w_j': uniform_central_derivative(th_j, h, 1, 4),
        'a_j': uniform_central_derivative(th_j, h, 2, 4),
        'w_e': uniform_central_derivative(th_e, h, 1, 4),
        'f1': two_r * sn * two_r * (1.0 - np.cos(th_e)),
        'f2': two_r * sn,
    }


def uniform_grid(
    t: FloatArray, start: float | None = None, end: float | None = None
) -> FloatArray:
    """A grid at the median sample period of stamps `t` [s], over [start, end] (default t's)."""
    dt = float(np.median(np.diff(t)))
    t0 = float(t[0]) if start is None else start
    t1 = float(t[-1]) if end is None else end
    grid: FloatArray = t0 + np.arange(round((t1 - t0) / dt) + 1, dtype=np.float64) * dt
    return grid[grid <= t1 + 1e-12]


def low_pass(cutoff: float, fs: float) -> FloatArray:
    """The zero-phase smoothing filter of every regressor column (4th-order Butterworth)."""
    sos: FloatArray = butter(4, cutoff, fs=fs, output='sos')
    return sos


@dataclass
class _Fit:
    """One weighted least-squares solve at one cut-off."""

    theta: FloatArray  # THETA_NAMES values [SI]
    cov: FloatArray  # their covariance, corrected for the filter's correlation
    residuals: list[FloatArray]
    relative: dict[str, float]
    grid_t: FloatArray
    share: dict[str, float]  # RMS of each parameter's term / its equation's largest term
    lost: int


def _fit(
    t: FloatArray,
    signals: tuple[FloatArray, FloatArray, FloatArray, FloatArray],
    prior: HypoSeaParams,
    load: BenchLoad,
    cutoff: float,
    iterations: int,
) -> _Fit:
    """The regression of the module docstring at one smoothing cut-off [Hz]."""
    theta_r, theta_e, current, voltage = signals
    dt = float(np.median(np.diff(t)))
    fs = 1.0 / dt
    grid = uniform_grid(t)
    sig = actuator_signals(grid, t, theta_r, theta_e, current, voltage, prior)
    sig['tau_known'] = load.inertia * sig['a_j'] + load.mgl * np.sin(sig['th_j'])  # [N m]
    sos = low_pass(cutoff, fs)
    margin = int(0.5 * fs)  # drop filter edge transients [samples]

    def smooth(y: FloatArray) -> FloatArray:
        out: FloatArray = sosfiltfilt(sos, y)[margin:-margin]
        return out

    s = {k: smooth(v) for k, v in sig.items()}
    G_er, G_je = prior.G_er, prior.G_je
    n = s['v'].size
    z = np.zeros(n)
    # Rows: theta = [R, L, K_T, I_r, b_r, K_e, K_e l_p, b_e, I_j, b_j]
    A1 = np.column_stack([s['i'], s['di'], s['w_r'], z, z, z, z, z, z, z])
    y1 = s['v']
    A2 = np.column_stack(
        [
            z,
            z,
            s['i'],
            -s['a_r'],
            -s['w_r'],
            -s['f1'] / G_er,
            -s['f2'] / G_er,
            -s['w_e'] / G_er,
            z,
            z,
        ]
    )
    y2 = z
    A3 = np.column_stack(
        [z, z, z, z, z, G_je * s['f1'], G_je * s['f2'], G_je * s['w_e'], -s['a_j'], -s['w_j']]
    )
    y3 = s['tau_known']
    blocks = [(A1, y1), (A2, y2), (A3, y3)]
    # Column scaling for conditioning (parameters span 1e-4 .. 1e4).
    scale = np.array(
        [
            prior.R_m,
            prior.L_m,
            prior.K_T,
            prior.I_r,
            max(prior.b_r, 1e-5),
            prior.K_e,
            prior.K_e * max(prior.l_p, 1e-3),
            max(prior.b_e, 1e-4),
            prior.I_j,
            max(prior.b_j, 1e-3),
        ]
    )
    weights = np.ones(3)
    theta = np.zeros(10)
    cov = np.eye(10)
    res: list[FloatArray] = []
    for _ in range(max(1, iterations)):
        A = np.vstack([b[0] * scale * np.sqrt(w) for b, w in zip(blocks, weights, strict=True)])
        y = np.concatenate([b[1] * np.sqrt(w) for b, w in zip(blocks, weights, strict=True)])
        sol, _resid, rank, _sv = np.linalg.lstsq(A, y, rcond=None)
        if rank < 10:
            raise IdentificationError(
                f'regression rank {rank} < 10: the data does not excite every parameter'
            )
        theta = sol * scale
        res = [b[1] - b[0] @ theta for b in blocks]
        var = np.array([max(float(np.mean(r**2)), 1e-30) for r in res])
        weights = 1.0 / var
        AtA = A.T @ A
        cov = np.linalg.inv(AtA) * np.outer(scale, scale)
    # Scale of each equation: the RMS of its largest term (V for E1, N m for E2 and E3).
    term_rms = [
        max(float(np.sqrt(np.mean((A[:, j] * theta[j]) ** 2))) for j in range(10))
        for A, _y in blocks
    ]
    relative = {
        e: float(np.sqrt(np.mean(r**2))) / max(s, 1e-12)
        for e, r, s in zip(EQUATIONS, res, term_rms, strict=True)
    }
    # how much each parameter's term weighs in the equations it appears in
    share = {
        name: max(
            float(np.sqrt(np.mean((A[:, j] * theta[j]) ** 2))) / max(rms, 1e-12)
            for (A, _y), rms in zip(blocks, term_rms, strict=True)
        )
        for j, name in enumerate(THETA_NAMES)
    }
    return _Fit(
        theta=theta,
        cov=cov * fs / (2.0 * cutoff),  # correlated residuals after the low-pass
        residuals=res,
        relative=relative,
        grid_t=grid[margin:-margin],
        share=share,
        lost=round((t[-1] - t[0]) / dt) + 1 - int(t.size),
    )


def _physical(fit: _Fit) -> tuple[dict[str, float], dict[str, float]]:
    """PHI_NAMES estimates and standard deviations (l_p from K_e and K_e l_p)."""
    est = dict(zip(THETA_NAMES, fit.theta, strict=True))
    sd = dict(zip(THETA_NAMES, np.sqrt(np.diag(fit.cov)), strict=True))
    K_e = est['K_e']
    names = ('R_m', 'L_m', 'K_T', 'I_r', 'I_j', 'b_r', 'b_e', 'b_j', 'K_e')
    estimates = {k: float(est[k]) for k in names}
    stds = {k: float(sd[k]) for k in names}
    l_p = est['K_e_l_p'] / K_e if K_e != 0.0 else math.nan
    var_lp = (
        (sd['K_e_l_p'] / K_e) ** 2
        + (est['K_e_l_p'] * sd['K_e'] / K_e**2) ** 2
        - 2 * est['K_e_l_p'] / K_e**3 * fit.cov[5, 6]
        if K_e != 0.0
        else math.inf
    )
    estimates['l_p'] = float(l_p)
    stds['l_p'] = float(np.sqrt(max(var_lp, 0.0)))
    return estimates, stds


def _correlations(cov: FloatArray) -> dict[str, tuple[float, str]]:
    """Each PHI parameter's largest |correlation| with another estimate, and which one."""
    d = np.sqrt(np.diag(cov))
    rho = cov / np.outer(d, d)
    out = {}
    for name in (*THETA_NAMES[:5], 'K_e', 'b_e', 'I_j', 'b_j'):
        j = THETA_NAMES.index(name)
        i = max((i for i in range(10) if i != j), key=lambda i: abs(rho[j, i]))
        out[name] = (float(abs(rho[j, i])), THETA_NAMES[i])
    j = THETA_NAMES.index('K_e_l_p')
    i = max((i for i in range(10) if i not in (j, 5)), key=lambda i: abs(rho[j, i]))
    out['l_p'] = (float(abs(rho[j, i])), THETA_NAMES[i])  # K_e itself is its own factor
    return out


def identify(
    t: FloatArray,
    theta_r: FloatArray,
    theta_e: FloatArray,
    current: FloatArray,
    voltage: FloatArray,
    prior: HypoSeaParams,
    load: BenchLoad | None = None,
    cutoff: float = 30.0,
    iterations: int = 3,
    robustness: bool = True,
) -> SysIdResult:
    """Identify the HypoSEA parameters from received samples (t [s] strictly increasing).

    `robustness`: also solve at 2/3 and 1.5 x the cut-off, for the spread of the estimates
    (SysIdResult.unseparated).
    """
    load = load or BenchLoad()
    t = np.asarray(t, dtype=float)
    if t.size < 2000:
        raise IdentificationError(f'{t.size} samples: need at least 2000 (2 s at 1 kHz)')
    if np.any(np.diff(t) <= 0):
        raise IdentificationError('stamps must be strictly increasing (sort and deduplicate)')
    fs = 1.0 / float(np.median(np.diff(t)))
    if not 0.0 < cutoff < 0.45 * fs:
        raise EstimatorParameterError(
            f'cutoff = {cutoff} Hz is out of range: allowed (0, {0.45 * fs:g}) at {fs:g} Hz'
        )
    signals = (theta_r, theta_e, current, voltage)
    fit = _fit(t, signals, prior, load, cutoff, iterations)
    estimates, stds = _physical(fit)
    if estimates['K_e'] <= 0:
        raise IdentificationError(
            f'identified K_e = {estimates["K_e"]:g} N/m is not positive: {_excitation(signals)}'
        )
    for k in ('R_m', 'L_m', 'K_T', 'I_r', 'I_j'):
        if estimates[k] <= 0:
            raise IdentificationError(
                f'identified {k} = {estimates[k]:g} is not positive: {_excitation(signals)}'
            )
    for k in ('b_r', 'b_e', 'b_j', 'l_p'):
        estimates[k] = max(estimates[k], 0.0)  # a tiny negative friction is noise
    spread: dict[str, float] = {}
    if robustness:
        others = []
        for fc in (cutoff * 2.0 / 3.0, cutoff * 1.5):
            if fc < 0.45 * fs:
                try:
                    others.append(_physical(_fit(t, signals, prior, load, fc, iterations))[0])
                except IdentificationError:
                    others.append(dict.fromkeys(estimates, math.nan))
        for k, v in estimates.items():
            values = [v] + [o[k] for o in others]
            span = max(values) - min(values) if all(map(math.isfinite, values)) else math.inf
            spread[k] = span / abs(v) if v else math.inf
    correlation = _correlations(fit.cov)
    return SysIdResult(
        estimates=estimates,
        std=stds,
        prior=prior.parameter_vector(),
        residual_rms={
            e: float(np.sqrt(np.mean(r**2))) for e, r in zip(EQUATIONS, fit.residuals, strict=True)
        },
        t=fit.grid_t,
        residuals=dict(zip(EQUATIONS, fit.residuals, strict=True)),
        samples=int(t.size),
        lost=fit.lost,
        relative_residual=fit.relative,
        correlation=correlation,
        cutoff_spread=spread,
        unseparated=_unseparated(estimates, stds, spread, correlation, _shares(fit.share)),
    )


EXCITED_DEFLECTION = 0.5  # [rad] spring deflection span that excites the spring terms


def _excitation(signals: tuple[FloatArray, FloatArray, FloatArray, FloatArray]) -> str:
    """What the record spans: the reason a parameter came out unphysical."""
    _theta_r, theta_e, current, voltage = signals
    spans = (
        f'the record spans spring deflection {1e3 * float(np.ptp(theta_e)):.1f} mrad, motor '
        f'current {float(np.ptp(current)):.2f} A, voltage {float(np.ptp(voltage)):.1f} V'
    )
    if float(np.ptp(theta_e)) >= EXCITED_DEFLECTION:
        return (
            f"{spans}: enough excitation, so the joint equation's load is wrong: it is a bench "
            'load (--load-inertia, --load-mgl); for a record of the robot (harness, hopping), '
            'whose joints the links load, record the Vicon poses too (record profile sysid) '
            'and identify with --load robot'
        )
    return (
        f'{spans}: it does not excite the actuator enough (deflect the spring over ~0.5 rad '
        'or more, e.g. a chirp or multisine torque within the limits: sysid_exciter)'
    )


def _shares(share: dict[str, float]) -> dict[str, float]:
    """Term weight of each PHI parameter; l_p needs both spring terms (l_p = K_e l_p / K_e)."""
    out = {k: v for k, v in share.items() if k != 'K_e_l_p'}
    out['l_p'] = min(share['K_e'], share['K_e_l_p'])
    return out


def separation_reasons(
    value: float,
    std: float,
    share: float,
    spread: float,
    correlation: tuple[float, str],
    max_relative_std: float = MAX_RELATIVE_STD,
    min_share: float = MIN_TERM_SHARE,
    max_spread: float = MAX_CUTOFF_SPREAD,
) -> list[str]:
    """Why one estimate is not determined by its record (module docstring); [] if it is.

    min_share: the share of its equation below which a term counts as not excited;
    max_spread: how far [relative] it may move with the smoothing cut-off.
    """
    reasons = []
    if share < min_share:
        reasons.append(
            f'its term is {100 * share:.1f} % of its equation (under {100 * min_share:.1f} %): '
            'not excited'
        )
    relative_std = std / abs(value) if value else math.inf
    if relative_std > max_relative_std:
        reasons.append(f'std {100 * relative_std:.1f} % of the estimate')
    if spread > max_spread:
        reasons.append(f'moves {100 * spread:.1f} % with the smoothing cut-off')
    rho, partner = correlation
    if rho > MAX_CORRELATION:
        reasons.append(f'correlation {rho:.3f} with {partner}')
    return reasons


def _unseparated(
    estimates: dict[str, float],
    stds: dict[str, float],
    spread: dict[str, float],
    correlation: dict[str, tuple[float, str]],
    share: dict[str, float],
) -> dict[str, str]:
    """Parameters this record does not determine, each with the reason (module docstring)."""
    out = {}
    for k, v in estimates.items():
        reasons = separation_reasons(v, stds[k], share[k], spread.get(k, 0.0), correlation[k])
        if reasons:
            out[k] = '; '.join(reasons)
    return out
