"""Regressors, lifts and LTV models: spec 04 RT-1 (y = F f(x0)), RT-2 (C e^{A delta} = F) and
RT-3 (the propagated LTV state reproduces the output)."""

import math

import numpy as np
import pytest
import scipy.linalg

from etcsim.estimation import range_difference_signal, slant_range, squared_range_signal
from etcsim.observability import (
    MODEL_DEGREE,
    gramian,
    integrate_velocity,
    lift,
    ltv_model,
    model_degree,
    regressor,
    regressor_difference,
    regressor_nav,
)

TARGETS = ["fixed", "known_velocity", "const_velocity", "const_accel"]
ALL_MODELS = [*TARGETS, "nav_current", "nav_known_current"]


def smooth_path(rng, t, dim):
    """A random smooth path: a quadratic plus two random sinusoids per axis, tens of metres."""
    c = rng.uniform(-50, 50, (3, dim))
    amp, freq, phase = (
        rng.uniform(5, 30, (2, dim)),
        rng.uniform(0.02, 0.3, (2, dim)),
        rng.uniform(0, 2 * np.pi, (2, dim)),
    )
    tt = t[:, None]
    p = c[0] + c[1] * tt / 50 + c[2] * (tt / 50) ** 2
    return p + sum(amp[i] * np.sin(freq[i] * tt + phase[i]) for i in range(2))


def random_state(rng, model, dim):
    """x0 for `model`: positions of tens of metres, velocities ~1 m/s, accelerations ~0.01."""
    scales = [30.0, 1.0, 0.01][: MODEL_DEGREE[model] + 1]
    return np.concatenate([rng.normal(0, s, dim) for s in scales])


def target_positions(model, x0, delta, v_known):
    """q(t) of each target model in closed form, (4.19), (4.40); K moves with v_known."""
    dim = v_known.size
    blocks = x0.reshape(-1, dim)
    if model == "known_velocity":
        return blocks[0] + delta[:, None] * v_known
    return sum(blocks[j] * delta[:, None] ** j / math.factorial(j) for j in range(len(blocks)))


@pytest.fixture
def times():
    """Samples of [10, 110] s: delta = t - t0 starts at t0 = 10, not at zero."""
    return np.linspace(10.0, 110.0, 501)


@pytest.mark.parametrize("dim", [2, 3], ids=["2d", "3d"])
@pytest.mark.parametrize("model", TARGETS)
def test_target_regressor_identity(rng, times, model, dim):
    """RT-1: |r^2 - ||p||^2 - F(t) f(x0)| <= 1e-9 max r^2 for A, K, B, C (K: p - delta v)."""
    delta = times - times[0]
    v_known = rng.normal(0, 1, dim)
    for _ in range(5):
        p = smooth_path(rng, times, dim)
        x0 = random_state(rng, model, dim)
        r = slant_range(p, target_positions(model, x0, delta, v_known))
        known = p - delta[:, None] * v_known if model == "known_velocity" else p
        y = squared_range_signal(r, known)
        F = regressor(model, times, p, v_known=v_known)
        assert F.shape == (times.size, lift(model, x0).size)
        assert np.max(np.abs(y - F @ lift(model, x0))) <= 1e-9 * np.max(r**2)


@pytest.mark.parametrize("dim", [2, 3], ids=["2d", "3d"])
def test_navigation_regressor_identity(rng, times, dim):
    """RT-1: r^2 - ||lambda||^2 = F_N f(rho0, v_c) (4.67), and with v_c known r^2 - ||lambda +
    delta v_c||^2 = [1, 2 lambda~^T] (||rho0||^2, rho0) (§6.3), to 1e-9 max r^2."""
    delta = times - times[0]
    for _ in range(5):
        lam = smooth_path(rng, times, dim)
        lam -= lam[0]
        rho0, vc = rng.normal(0, 30, dim), rng.normal(0, 0.5, dim)
        r = slant_range(rho0 + lam + delta[:, None] * vc, np.zeros(dim))
        w = lift("nav_current", np.concatenate([rho0, vc]))
        y = squared_range_signal(r, lam)
        assert np.max(np.abs(y - regressor_nav(times, lam) @ w)) <= 1e-9 * np.max(r**2)
        lam_known = lam + delta[:, None] * vc
        y = squared_range_signal(r, lam_known)
        F = regressor_nav(times, lam, vc_known=vc)
        assert np.max(np.abs(y - F @ lift("nav_known_current", rho0))) <= 1e-9 * np.max(r**2)


@pytest.mark.parametrize("model", ["fixed", "const_velocity", "const_accel"])
def test_difference_regressor_identity_with_corrected_factors(rng, times, model):
    """RT-1: r1^2 - r2^2 + ||p2||^2 - ||p1||^2 = [2d^T, 2 delta d^T, delta^2 d^T] x0 (§5, with
    the factors 2, 2, 1 that (4.56)/(4.60) omit), to 1e-9 max r^2."""
    delta = times - times[0]
    for _ in range(5):
        p1, p2 = smooth_path(rng, times, 2), smooth_path(rng, times, 2)
        x0 = random_state(rng, model, 2)
        q = target_positions(model, x0, delta, np.zeros(2))
        r1, r2 = slant_range(p1, q), slant_range(p2, q)
        y = range_difference_signal(r1, r2, p1, p2)
        F = regressor_difference(model, times, p1, p2)
        assert F.shape == (times.size, x0.size)
        assert np.max(np.abs(y - F @ x0)) <= 1e-9 * max(np.max(r1**2), np.max(r2**2))


def test_lift_matches_the_table_of_section_4_0():
    """Spec 04 §4.0: w = (||q0||^2, q0^T v0, q0^T a + ||v0||^2, v0^T a, ||a||^2, q0, v0, a) for
    C, and the RT-11 lift (2500, -4.5, 0.1525, 30, -40, 0.25, 0.3) for B."""
    np.testing.assert_allclose(
        lift("const_velocity", [30, -40, 0.25, 0.3]), [2500, -4.5, 0.1525, 30, -40, 0.25, 0.3]
    )
    q, v, a = np.array([1.0, 2.0]), np.array([3.0, -1.0]), np.array([0.5, 0.25])
    expected = [q @ q, q @ v, q @ a + v @ v, v @ a, a @ a, *q, *v, *a]
    np.testing.assert_allclose(lift("const_accel", np.concatenate([q, v, a])), expected)
    np.testing.assert_allclose(lift("nav_known_current", [0, 0, 50]), [2500, 0, 0, 50])


def test_model_degrees():
    """Spec 04 §8.3: degree 0 for A, K, nav-known; 1 for B, NAV; 2 for C."""
    assert [model_degree(m) for m in ALL_MODELS] == [0, 0, 1, 2, 1, 0]


def ltv_path(model, rng, times, dim):
    """The path C(t) reads: tracker positions, or lambda (zero at t0) for navigation."""
    path = smooth_path(rng, times, dim)
    return path - path[0] if model.startswith("nav_") else path


@pytest.mark.parametrize("model", ALL_MODELS)
def test_method_1_equals_method_2(rng, times, model):
    """RT-2: C(t) e^{A delta} = F(t) to 1e-12 relative (4.32), (4.79), and the quadrature of the
    Method-2 Gramian (4.31) equals int F^T F; A is nilpotent."""
    dim, t0 = 3, times[0]
    v_known = rng.normal(0, 1, dim)
    A, B, c_row = ltv_model(model, dim, v_known=v_known)
    path = ltv_path(model, rng, times, dim)
    if model.startswith("nav_"):
        F = regressor_nav(times, path, vc_known=v_known if model == "nav_known_current" else None)
        assert B is not None and B.shape == (A.shape[0], dim)
    else:
        F = regressor(model, times, path, v_known=v_known)
        assert B is None
    C = c_row(times, path, t0)
    rows = np.stack([C[k] @ scipy.linalg.expm(A * (tk - t0)) for k, tk in enumerate(times)])
    np.testing.assert_allclose(rows, F, rtol=0, atol=1e-12 * np.abs(F).max())
    np.testing.assert_allclose(gramian(times, rows), gramian(times, F), rtol=1e-12)
    assert not np.linalg.matrix_power(A, MODEL_DEGREE[model] + 1).any()
    np.testing.assert_array_equal(c_row(times[7], path[7], t0), C[7])


@pytest.mark.parametrize("model", ALL_MODELS)
def test_propagated_ltv_state_reproduces_the_output(rng, times, model):
    """RT-3: z(t) = e^{A delta} f(x0) (+ B lambda(t) for navigation) gives C(t) z(t) = r^2 -
    ||p||^2 (targets; K: p - delta v) or r^2 + ||lambda||^2 (navigation), to 1e-9 relative."""
    dim, t0 = 2, times[0]
    delta = times - t0
    v_known = rng.normal(0, 1, dim)
    A, B, c_row = ltv_model(model, dim, v_known=v_known)
    path = ltv_path(model, rng, times, dim)
    x0 = random_state(rng, model, dim)
    if model == "nav_current":
        r = slant_range(x0[:dim] + path + delta[:, None] * x0[dim:], np.zeros(dim))
        displacement, y = path, r**2 + np.sum(path**2, axis=1)
    elif model == "nav_known_current":  # the input is u + v_c, integrated lambda~
        displacement = path + delta[:, None] * v_known
        r = slant_range(x0 + displacement, np.zeros(dim))
        y = r**2 + np.sum(displacement**2, axis=1)
    else:
        r = slant_range(path, target_positions(model, x0, delta, v_known))
        known = path - delta[:, None] * v_known if model == "known_velocity" else path
        y = squared_range_signal(r, known)
    z0 = lift(model, x0)
    z = np.stack([scipy.linalg.expm(A * d) @ z0 for d in delta])
    if B is not None:
        z += displacement @ B.T
    output = np.einsum("ij,ij->i", c_row(times, path, t0), z)
    np.testing.assert_allclose(output, y, rtol=0, atol=1e-9 * np.abs(y).max())


def test_integrate_velocity_is_the_trapezoid_rule():
    """lambda(t0) = 0; exact for velocities linear in t; O(h^2) for Example 2's u (RT-9)."""
    t = np.linspace(0.0, 10.0, 41)
    u = np.column_stack([2.0 + 0 * t, 3.0 * t])
    np.testing.assert_allclose(integrate_velocity(t, u), np.column_stack([2 * t, 1.5 * t**2]))
    t = np.arange(0.0, 300.0 + 1e-9, 0.1)
    u = np.column_stack([10 * np.cos(0.2 * t), -10 * np.sin(0.2 * t), 2 * np.sin(t) - 0.3])
    lam = np.column_stack(
        [50 * np.sin(0.2 * t), 50 * (np.cos(0.2 * t) - 1), 2 - 2 * np.cos(t) - 0.3 * t]
    )
    # trapezoid error h^2/12 (u'(t) - u'(0)): below 0.1^2 / 12 * 2 * max|u'| = 3.4e-3 m
    assert np.max(np.abs(integrate_velocity(t, u) - lam)) < 3.4e-3


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: model_degree("constant"), "`model` must be one of"),
        (lambda: regressor("nav_current", [0, 1], np.zeros((2, 2))), "use regressor_nav"),
        (lambda: regressor("known_velocity", [0, 1], np.zeros((2, 2))), "`v_known` is required"),
        (lambda: regressor("fixed", [0, 1], np.zeros((3, 2))), r"`path` must have shape \(2, n\)"),
        (lambda: regressor("fixed", [[0, 1]], np.zeros((2, 2))), "`t` must be a non-empty 1-D"),
        (lambda: lift("const_velocity", [1.0, 2.0, 3.0]), "`x0` must be a stack of 2"),
        (lambda: ltv_model("fixed", 0), "`n` must be >= 1"),
        (lambda: ltv_model("nav_known_current", 2), "`v_known` is required"),
        (
            lambda: regressor_difference("nav_current", [0, 1], np.zeros((2, 2)), np.zeros((2, 2))),
            "target model",
        ),
        (lambda: integrate_velocity([0, 1, 1], np.zeros((3, 2))), "strictly increasing"),
    ],
    ids=[
        "model",
        "nav-in-target",
        "v_known",
        "path-shape",
        "t-shape",
        "lift",
        "n",
        "vc",
        "diff-nav",
        "t-order",
    ],
)
def test_bad_input_names_the_argument(call, message):
    """A ValueError names the offending argument."""
    with pytest.raises(ValueError, match=message):
        call()
