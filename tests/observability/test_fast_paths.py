"""The observability fast paths agree with the plain formulas of spec 04 over random inputs.

What runs in place of a formula: every regressor is one generic construction over the model's
degree (`regressors._regressor`, the `equivalent_target` reduction), and the twin search hands
`least_squares` an analytic Jacobian. Here the regressors are compared with their rows as
spec 04 writes them, model by model, and the Jacobian with the complex-step derivative of the
residual (exact to rounding), to 1e-12. Covered elsewhere: the nilpotent exponential of the
LTV filters against expm (tests/observability/test_filters.py) and the raw Gramian against the
trapezoid quadrature (tests/observability/test_gramian.py).
"""

import numpy as np
import pytest

import etcsim.observability.twins as twins
from etcsim.observability import (
    find_twins,
    model_ranges,
    regressor,
    regressor_difference,
    regressor_nav,
)

T = np.linspace(10.0, 110.0, 201)
DELTA = T - T[0]


def rows(*columns) -> np.ndarray:
    """Stack scalar columns (N,) and vector blocks (N, n) side by side."""
    return np.column_stack([c[:, None] if c.ndim == 1 else c for c in columns])


def assert_rows(fast: np.ndarray, plain: np.ndarray) -> None:
    np.testing.assert_allclose(fast, plain, rtol=0, atol=1e-12 * np.abs(plain).max())


@pytest.mark.parametrize("dim", [2, 3], ids=["2d", "3d"])
def test_target_regressors_are_the_rows_of_section_4_0(rng, dim):
    """A: [1, -2p^T]; K: [1, -2 p~^T], p~ = p - delta v; B: [1, 2 delta, delta^2, -2p^T,
    -2 delta p^T]; C: [1, 2 delta, delta^2, delta^3, delta^4 / 4, -2p^T, -2 delta p^T,
    -delta^2 p^T] (4.10), (4.22), (4.42)."""
    p = rng.normal(0.0, 50.0, (T.size, dim))
    v = rng.normal(0.0, 1.0, dim)
    one, d = np.ones(T.size), DELTA[:, None]
    p_k = p - d * v
    plain = {
        "fixed": rows(one, -2 * p),
        "known_velocity": rows(one, -2 * p_k),
        "const_velocity": rows(one, 2 * DELTA, DELTA**2, -2 * p, -2 * d * p),
        "const_accel": rows(
            one, 2 * DELTA, DELTA**2, DELTA**3, DELTA**4 / 4, -2 * p, -2 * d * p, -(d**2) * p
        ),
    }
    for model, expected in plain.items():
        assert_rows(regressor(model, T, p, v_known=v), expected)


@pytest.mark.parametrize("dim", [2, 3], ids=["2d", "3d"])
def test_navigation_regressors_are_4_67_and_section_6_3(rng, dim):
    """F_N = [1, 2 delta, delta^2, 2 lambda^T, 2 delta lambda^T]; with v_c known
    [1, 2 lambda~^T], lambda~ = lambda + delta v_c."""
    lam = rng.normal(0.0, 50.0, (T.size, dim))
    vc = rng.normal(0.0, 0.5, dim)
    one, d = np.ones(T.size), DELTA[:, None]
    assert_rows(regressor_nav(T, lam), rows(one, 2 * DELTA, DELTA**2, 2 * lam, 2 * d * lam))
    assert_rows(regressor_nav(T, lam, vc_known=vc), rows(one, 2 * (lam + d * vc)))


def test_difference_regressors_are_section_5(rng):
    """[2d^T] (A), [2d^T, 2 delta d^T] (B), [2d^T, 2 delta d^T, delta^2 d^T] (C), d = p2 - p1."""
    p1, p2 = rng.normal(0.0, 50.0, (2, T.size, 3))
    diff, d = p2 - p1, DELTA[:, None]
    blocks = [2 * diff, 2 * d * diff, d**2 * diff]
    for model, k in (("fixed", 1), ("const_velocity", 2), ("const_accel", 3)):
        assert_rows(regressor_difference(model, T, p1, p2), rows(*blocks[:k]))


@pytest.mark.parametrize(
    ("model", "dim"),
    [("fixed", 2), ("const_velocity", 2), ("const_accel", 3), ("nav_current", 3)],
)
def test_twin_search_jacobian_is_the_derivative_of_its_residual(rng, monkeypatch, model, dim):
    """The analytic Jacobian handed to least_squares (§8.4) equals the complex-step derivative
    Im r(x + i h e_j) / h of the residual it is handed with, at random states."""
    calls = []

    def recording(fun, x0, jac, **options):
        calls.append((fun, jac))
        raise StopIteration  # one start is enough to capture the pair

    monkeypatch.setattr(twins, "least_squares", recording)
    degree = {"fixed": 0, "const_velocity": 1, "const_accel": 2, "nav_current": 1}[model]
    paths = [rng.normal(0.0, 40.0, (T.size, dim)) for _ in range(2)]
    truth = rng.normal(0.0, 5.0, (degree + 1) * dim)
    ranges = [model_ranges(model, T, p, truth) for p in paths]
    with pytest.raises(StopIteration):
        find_twins(model, T, paths, ranges, n_starts=1)
    residual, jacobian = calls[0]
    h = 1e-30
    for _ in range(5):
        x = rng.normal(0.0, 20.0, truth.size)
        plain = np.column_stack([residual(x + 1j * h * e).imag / h for e in np.eye(x.size)])
        assert_rows(jacobian(x), plain)
