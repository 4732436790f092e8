"""Finite-difference derivatives (thesis 6.4.3-6.4.6, Tables 6.2 and 6.3), any sampling.

The weights are solved from the actual sample stamps (Fornberg's recursion, the stable way to
solve the Vandermonde system), so lost packets (6.4.6) simply give an irregular stencil. On a
uniform grid they reproduce the tables: backward differences (online, causal; Table 6.2) of
accuracy order n for derivative m use m + n points; central differences (offline; Table 6.3)
of even order n use 2 floor((m + 1)/2) - 1 + n points.

Misprints in the thesis, checked by the tests: the 2nd-derivative 4th-order backward f(x-4)
coefficient is 61/12 (the text of 6.4.4 prints 16/12); the 1st-derivative 3rd-order f(x)
coefficient is 11/6 (Table 6.2 prints 11/16); Table 6.3's 3rd-derivative rows drop the sign
change (they are antisymmetric: order 2 is [-1/2, 1, 0, -1, 1/2]).
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np
from numpy.typing import ArrayLike, NDArray

from jimi_estimator.errors import EstimatorParameterError, MeasurementError

FloatArray = NDArray[np.float64]


def fornberg_weights(x0: float, xs: ArrayLike, m: int) -> FloatArray:
    """Weights w with f^(m)(x0) ~= sum_k w_k f(xs_k), exact for polynomials of degree < len(xs).

    Fornberg (1988), 'Generation of finite difference formulas on arbitrarily spaced grids'.
    xs need not be ordered or uniform, only distinct; units: w has units of 1/[x]^m.
    """
    nodes = np.asarray(xs, dtype=float)
    n = nodes.size
    if m < 0 or n <= m:
        raise EstimatorParameterError(
            f'derivative order m = {m} needs at least m + 1 points, got {n}'
        ) from None
    c = np.zeros((n, m + 1))
    c[0, 0] = 1.0
    c1 = 1.0
    c4 = nodes[0] - x0
    for i in range(1, n):
        mn = min(i, m)
        c2 = 1.0
        c5 = c4
        c4 = nodes[i] - x0
        for j in range(i):
            c3 = nodes[i] - nodes[j]
            if c3 == 0.0:
                raise MeasurementError(f'repeated sample position {nodes[i]!r}') from None
            c2 *= c3
            if j == i - 1:
                for k in range(mn, 0, -1):
                    c[i, k] = c1 * (k * c[i - 1, k - 1] - c5 * c[i - 1, k]) / c2
                c[i, 0] = -c1 * c5 * c[i - 1, 0] / c2
            for k in range(mn, 0, -1):
                c[j, k] = (c4 * c[j, k] - k * c[j, k - 1]) / c3
            c[j, 0] = c4 * c[j, 0] / c3
        c1 = c2
    return c[:, m]


def _exact_weights(offsets: list[int], m: int) -> list[Fraction]:
    """Exact rational weights on integer offsets (solves the Vandermonde system in Q)."""
    n = len(offsets)
    rows = [[Fraction(o) ** k for o in offsets] for k in range(n)]
    rhs = [Fraction(0)] * n
    factorial = 1
    for k in range(1, m + 1):
        factorial *= k
    rhs[m] = Fraction(factorial)
    # Gauss-Jordan elimination in exact arithmetic.
    a = [[*row, rhs[i]] for i, row in enumerate(rows)]
    for col in range(n):
        pivot = next(r for r in range(col, n) if a[r][col] != 0)
        a[col], a[pivot] = a[pivot], a[col]
        inv = 1 / a[col][col]
        a[col] = [v * inv for v in a[col]]
        for r in range(n):
            if r != col and a[r][col] != 0:
                factor = a[r][col]
                a[r] = [vr - factor * vc for vr, vc in zip(a[r], a[col], strict=True)]
    return [a[i][n] for i in range(n)]


def backward_coefficients(m: int, order: int) -> list[Fraction]:
    """Table 6.2: coefficients of f(x), f(x-1), ..., f(x-(m+order-1)) (times 1/h^m)."""
    if not 1 <= m <= 4 or not 1 <= order <= 4:
        raise EstimatorParameterError(f'backward difference m={m}, order={order}: allowed 1..4')
    return _exact_weights([-k for k in range(m + order)], m)


def central_coefficients(m: int, order: int) -> list[Fraction]:
    """Table 6.3: coefficients of f(x-p) .. f(x+p) (times 1/h^m), order even."""
    if not 1 <= m <= 4 or order not in (2, 4, 6, 8):
        raise EstimatorParameterError(
            f'central difference m={m}, order={order}: allowed m 1..4, order 2, 4, 6, 8'
        )
    half = (m + 1) // 2 - 1 + order // 2
    return _exact_weights(list(range(-half, half + 1)), m)


def central_derivative(t: ArrayLike, y: ArrayLike, m: int = 1, order: int = 4) -> FloatArray:
    """Offline derivative d^m y/dt^m at every stamp of an irregularly sampled series.

    Each point uses the same number of neighbours as the uniform central stencil of Table 6.3,
    taken by index on both sides (so a lost packet widens the stencil), with weights solved
    from the actual stamps; near the ends the stencil is shifted inward (still exact for
    polynomials of degree < stencil size). t [s] strictly increasing.
    """
    times = np.asarray(t, dtype=float)
    values = np.asarray(y, dtype=float)
    if times.ndim != 1 or values.shape[0] != times.size:
        raise MeasurementError(
            f'central_derivative: t {times.shape} and y {values.shape} differ'
        ) from None
    if np.any(np.diff(times) <= 0.0):
        raise MeasurementError('central_derivative: stamps must be strictly increasing') from None
    size = len(central_coefficients(m, order))
    half = size // 2
    n = times.size
    if n < size:
        raise MeasurementError(f'central_derivative: {n} samples, stencil needs {size}') from None
    out = np.empty(values.shape, dtype=float)
    # Vectorized path: group interior points by their (normalized) stencil shape would be an
    # optimization; the direct loop is O(n size^2) and fast enough offline.
    starts = np.clip(np.arange(n) - half, 0, n - size)
    cache: dict[tuple[int, ...], FloatArray] = {}
    resolution = 1e-7  # stencils equal to 0.1 us share their weights [s]
    for k in range(n):
        s = starts[k]
        local = times[s : s + size] - times[k]
        key = (k - s, *np.round(local / resolution).astype(int))
        w = cache.get(key)
        if w is None:
            w = fornberg_weights(0.0, local, m)
            if len(cache) < 4096:
                cache[key] = w
        out[k] = w @ values[s : s + size]
    return out


def uniform_central_derivative(y: ArrayLike, h: float, m: int = 1, order: int = 4) -> FloatArray:
    """Central derivative of a uniformly sampled series (step h [s]), ends one-sided."""
    values = np.asarray(y, dtype=float)
    coeffs = np.array([float(c) for c in central_coefficients(m, order)])
    size = coeffs.size
    half = size // 2
    out = np.empty_like(values)
    kernel = coeffs[::-1]
    if values.ndim == 1:
        out[half:-half] = np.convolve(values, kernel, mode='valid')
    else:
        for col in range(values.shape[1]):
            out[half:-half, col] = np.convolve(values[:, col], kernel, mode='valid')
    out[half:-half] /= h**m
    grid = np.arange(size) * h
    for k in list(range(half)) + list(range(values.shape[0] - half, values.shape[0])):
        s = min(max(k - half, 0), values.shape[0] - size)
        w = fornberg_weights(k * h, grid + s * h, m)
        out[k] = w @ values[s : s + size]
    return out


class BackwardDifferentiator:
    """Online (causal) derivative of order m from the last m + order samples (Table 6.2).

    Stamps come from the data, so a lost packet gives an irregular stencil; the weights are
    re-solved only when the stamp spacing pattern changes (the common 1 kHz case is cached).
    A fixed ring buffer keeps the per-sample cost low (it runs at 1 kHz per actuator).
    """

    def __init__(self, m: int = 1, order: int = 4):
        """m: derivative (1..4); order: accuracy order (1..4)."""
        backward_coefficients(m, order)  # validates m and order
        self.m = m
        self.size = m + order
        self._t = np.zeros(self.size)
        self._y: FloatArray | None = None
        self._count = 0
        self._cache: dict[tuple[int, ...], FloatArray] = {}

    def reset(self) -> None:
        """Forget the history (after a long gap)."""
        self._count = 0

    @property
    def ready(self) -> bool:
        """True once the stencil is full."""
        return self._count >= self.size

    def push(self, t: float, y: ArrayLike) -> FloatArray | None:
        """Add a sample (t [s] strictly increasing); return the derivative at t once ready."""
        value = np.asarray(y, dtype=float)
        if self._count and t <= self._t[-1]:
            raise MeasurementError(f'stamp {t!r} does not follow {self._t[-1]!r}') from None
        if self._y is None or self._y.shape[1:] != value.shape:
            self._y = np.zeros((self.size, *value.shape))
            self._count = 0
        self._t[:-1] = self._t[1:]
        self._t[-1] = t
        self._y[:-1] = self._y[1:]
        self._y[-1] = value
        self._count += 1
        if self._count < self.size:
            return None
        offsets = self._t - t
        key = tuple(np.round(offsets * 1e7).astype(int).tolist())  # 0.1 us resolution
        w = self._cache.get(key)
        if w is None:
            w = fornberg_weights(0.0, offsets, self.m)
            if len(self._cache) < 1024:
                self._cache[key] = w
        out: FloatArray = w @ self._y
        return out
