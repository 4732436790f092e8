"""Finite differences: Tables 6.2 / 6.3, the 61/12 misprint, irregular sampling."""

from fractions import Fraction

import numpy as np
import pytest

from jimi_estimator.errors import MeasurementError
from jimi_estimator.finite_diff import (
    BackwardDifferentiator,
    backward_coefficients,
    central_coefficients,
    central_derivative,
    fornberg_weights,
)

F = Fraction

# Table 6.2 as it should read (rows of the thesis that are misprinted are corrected here and
# flagged below).
TABLE_6_2 = {
    (1, 1): [1, -1],
    (1, 2): [F(3, 2), -2, F(1, 2)],
    (1, 3): [F(11, 6), -3, F(3, 2), F(-1, 3)],  # thesis prints 11/16
    (1, 4): [F(25, 12), -4, 3, F(-4, 3), F(1, 4)],
    (2, 1): [1, -2, 1],
    (2, 2): [2, -5, 4, -1],
    (2, 3): [F(35, 12), F(-26, 3), F(19, 2), F(-14, 3), F(11, 12)],
    (2, 4): [F(15, 4), F(-77, 6), F(107, 6), -13, F(61, 12), F(-5, 6)],
    (3, 1): [1, -3, 3, -1],
    (3, 2): [F(5, 2), -9, 12, -7, F(3, 2)],
    (3, 3): [F(17, 4), F(-71, 4), F(59, 2), F(-49, 2), F(41, 4), F(-7, 4)],
    (3, 4): [F(49, 8), -29, F(461, 8), -62, F(307, 8), -13, F(15, 8)],
}
TABLE_6_3 = {
    (1, 2): [F(-1, 2), 0, F(1, 2)],
    (1, 4): [F(1, 12), F(-2, 3), 0, F(2, 3), F(-1, 12)],
    (1, 6): [F(-1, 60), F(3, 20), F(-3, 4), 0, F(3, 4), F(-3, 20), F(1, 60)],
    (1, 8): [
        F(1, 280),
        F(-4, 105),
        F(1, 5),
        F(-4, 5),
        0,
        F(4, 5),
        F(-1, 5),
        F(4, 105),
        F(-1, 280),
    ],  # thesis prints -4/105 and -1/280 on the right: antisymmetry says +
    (2, 2): [1, -2, 1],
    (2, 4): [F(-1, 12), F(4, 3), F(-5, 2), F(4, 3), F(-1, 12)],
    (2, 6): [F(1, 90), F(-3, 20), F(3, 2), F(-49, 18), F(3, 2), F(-3, 20), F(1, 90)],
    (2, 8): [
        F(-1, 560),
        F(8, 315),
        F(-1, 5),
        F(8, 5),
        F(-205, 72),
        F(8, 5),
        F(-1, 5),
        F(8, 315),
        F(-1, 560),
    ],
    (3, 2): [F(-1, 2), 1, 0, -1, F(1, 2)],  # thesis: '1 -4 0 -4 1' (garbled)
}


@pytest.mark.parametrize(('key', 'row'), TABLE_6_2.items())
def test_backward_table_6_2(key, row):
    m, order = key
    assert backward_coefficients(m, order) == [F(v) for v in row]


def test_second_derivative_fourth_order_f_x_minus_4_is_61_over_12():
    coeffs = backward_coefficients(2, 4)
    assert coeffs[4] == F(61, 12)
    assert coeffs[4] != F(16, 12)  # the misprint in the text of 6.4.4
    # With the misprint the formula is not even exact for a constant.
    misprinted = [*coeffs[:4], F(16, 12), coeffs[5]]
    assert sum(coeffs) == 0 and sum(misprinted) != 0


@pytest.mark.parametrize(('key', 'row'), TABLE_6_3.items())
def test_central_table_6_3(key, row):
    m, order = key
    assert central_coefficients(m, order) == [F(v) for v in row]


def test_fornberg_on_uniform_grid_matches_exact_tables():
    for (m, _order), row in TABLE_6_2.items():
        xs = -np.arange(len(row), dtype=float)
        np.testing.assert_allclose(
            fornberg_weights(0.0, xs, m), [float(v) for v in row], rtol=1e-10, atol=1e-10
        )


def test_irregular_sampling_is_exact_for_polynomials():
    rng = np.random.default_rng(0)
    t = np.cumsum(rng.choice([1e-3, 2e-3, 3e-3], size=60, p=[0.9, 0.07, 0.03]))
    coef = rng.normal(size=5)
    y = np.polyval(coef, t)
    dy = np.polyval(np.polyder(coef), t)
    np.testing.assert_allclose(central_derivative(t, y, 1, 4), dy, rtol=1e-6, atol=1e-6)
    d2 = np.polyval(np.polyder(coef, 2), t)
    np.testing.assert_allclose(central_derivative(t, y, 2, 4), d2, rtol=1e-5, atol=1e-4)
    bd = BackwardDifferentiator(1, 4)
    for tk, yk, dk in zip(t, y, dy, strict=True):
        out = bd.push(tk, yk)
        if out is not None:
            assert out == pytest.approx(dk, rel=1e-6, abs=1e-6)


def test_fourth_order_converges_at_fourth_order_on_sine():
    errors = []
    for h in (4e-3, 2e-3):
        t = np.arange(0, 1, h)
        y = np.sin(7 * t)
        bd = BackwardDifferentiator(1, 4)
        err = 0.0
        for tk, yk in zip(t, y, strict=True):
            out = bd.push(tk, yk)
            if out is not None:
                err = max(err, abs(float(out) - 7 * np.cos(7 * tk)))
        errors.append(err)
    assert errors[0] / errors[1] == pytest.approx(16.0, rel=0.15)


def test_backward_stamps_must_increase():
    bd = BackwardDifferentiator(1, 2)
    bd.push(0.0, 1.0)
    with pytest.raises(MeasurementError, match='does not follow'):
        bd.push(0.0, 2.0)
