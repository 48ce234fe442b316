"""Kinematic transitions and the process-noise conventions of specs 04, 05 and 06."""

import math

import numpy as np
import pytest
from scipy.linalg import expm

from etcsim.estimation.motion import (
    scaled_sample_noise,
    state_dim,
    substep_noise,
    transition,
    white_noise_acceleration,
)

MODELS = [(dim, degree) for dim in (2, 3) for degree in (0, 1, 2)]
IDS = [f"{dim}d-degree{degree}" for dim, degree in MODELS]


def generator(dim, degree):
    """The nilpotent A of dx/dt = A x that shifts each block into the one above."""
    return np.kron(np.eye(degree + 1, k=1), np.eye(dim))


@pytest.mark.parametrize(("dim", "degree"), MODELS, ids=IDS)
def test_transition_composes(dim, degree):
    """Phi(a) Phi(b) = Phi(a + b), to 1e-12 relative."""
    np.testing.assert_allclose(
        transition(0.7, dim, degree) @ transition(2.3, dim, degree),
        transition(3.0, dim, degree),
        rtol=1e-12,
        atol=1e-12,
    )


@pytest.mark.parametrize(("dim", "degree"), MODELS, ids=IDS)
def test_transition_is_the_matrix_exponential(dim, degree):
    """Phi(dt) = expm(A dt) for the nilpotent A (spec 04 (4.32)), to 1e-12; Phi(0) = I."""
    a = generator(dim, degree)
    np.testing.assert_allclose(transition(1.7, dim, degree), expm(1.7 * a), atol=1e-12)
    assert np.array_equal(transition(0.0, dim, degree), np.eye(state_dim(dim, degree)))


def test_transition_blocks_are_the_spec_matrices():
    """Spec 04 §7.1 [[I, dI], [0, I]] and §7.2 [[I, dI, d^2/2 I], [0, I, dI], [0, 0, I]], exact."""
    d, i, o = 0.5, np.eye(3), np.zeros((3, 3))
    assert np.array_equal(transition(d, 3, 1), np.block([[i, d * i], [o, i]]))
    expected = np.block([[i, d * i, d**2 / 2 * i], [o, i, d * i], [o, o, i]])
    assert np.array_equal(transition(d, 3, 2), expected)


def test_white_noise_acceleration_is_spec05_q_b():
    """Spec 05 §5.2: Q_B = q~ [[T^3/3 I, T^2/2 I], [T^2/2 I, T I]], T = 2 s, q~ = 1e-5, exact."""
    t, q = 2.0, 1e-5
    i = np.eye(2)
    expected = q * np.block([[t**3 / 3 * i, t**2 / 2 * i], [t**2 / 2 * i, t * i]])
    np.testing.assert_allclose(white_noise_acceleration(q, t, 2, 1), expected, rtol=1e-15)


def test_white_noise_jerk_is_the_constant_acceleration_closed_form():
    """Degree 2: q~ [[T^5/20, T^4/8, T^3/6], [T^4/8, T^3/3, T^2/2], [T^3/6, T^2/2, T]] (x) I."""
    t = 0.3
    pattern = np.array(
        [
            [t**5 / 20, t**4 / 8, t**3 / 6],
            [t**4 / 8, t**3 / 3, t**2 / 2],
            [t**3 / 6, t**2 / 2, t],
        ]
    )
    got = white_noise_acceleration(2.0, t, 3, 2)
    np.testing.assert_allclose(got, 2.0 * np.kron(pattern, np.eye(3)), rtol=1e-14)


@pytest.mark.parametrize("degree", [1, 2], ids=["cv", "ca"])
def test_white_noise_is_the_integral_and_a_semigroup(degree):
    """Q(T) = q~ int_0^T Phi(s) G G^T Phi(s)^T ds (Gauss-Legendre, 1e-13) and
    Q(a + b) = Phi(b) Q(a) Phi(b)^T + Q(b) (1e-13 relative)."""
    dim, t, q = 2, 1.5, 0.4
    g = np.zeros((state_dim(dim, degree), dim))
    g[-dim:] = np.eye(dim)
    nodes, weights = np.polynomial.legendre.leggauss(8)
    quad = sum(
        w * transition(s, dim, degree) @ g @ g.T @ transition(s, dim, degree).T
        for s, w in zip(0.5 * t * (nodes + 1), 0.5 * t * weights, strict=True)
    )
    np.testing.assert_allclose(white_noise_acceleration(q, t, dim, degree), q * quad, rtol=1e-13)
    a, b = 0.4, 1.1
    phi = transition(b, dim, degree)
    composed = phi @ white_noise_acceleration(q, a, dim, degree) @ phi.T
    composed += white_noise_acceleration(q, b, dim, degree)
    np.testing.assert_allclose(
        composed, white_noise_acceleration(q, a + b, dim, degree), rtol=1e-13
    )


def test_scaled_sample_noise_is_linear_in_dt():
    """Spec 04 §7: Q_d = Q dt / T_s; the Example 1 EKF Q at dt = T_s is the table value."""
    q = 1e-5 * np.diag([10.0, 10.0, 1.0, 1.0])
    assert np.array_equal(scaled_sample_noise(q, 0.1, 0.1), q)
    np.testing.assert_allclose(scaled_sample_noise(q, 0.25, 0.1), 2.5 * q, rtol=1e-15)
    assert not scaled_sample_noise(q, 0.0, 0.1).any()


def test_substep_noise_is_spec06_q_ep():
    """Spec 06 U5: Q = 1e-3 diag(1, 1, 0.1, 0.1), M = 20 sub-steps of 0.1 s over T_s = 2 s give,
    per axis, [[0.02247, 0.0019], [0.0019, 0.002]] (1e-13 relative)."""
    q = 1e-3 * np.diag([1.0, 1.0, 0.1, 0.1])
    got = substep_noise(q, 2.0, 0.1, 2, 1)
    per_axis = np.array([[0.02247, 0.0019], [0.0019, 0.002]])
    np.testing.assert_allclose(got, np.kron(per_axis, np.eye(2)), rtol=1e-13)


def test_one_step_with_q_ep_equals_m_substeps(rng):
    """Spec 06 U5: Phi(T) P Phi(T)^T + Q_ep equals 20 sub-steps P <- Phi P Phi^T + Q (1e-13)."""
    q = 1e-3 * np.diag([1.0, 1.0, 1.0, 0.1, 0.1, 0.1])
    a = rng.standard_normal((6, 6))
    p0 = a @ a.T + np.eye(6)
    p = p0.copy()
    phi = transition(0.1, 3, 1)
    for _ in range(20):
        p = phi @ p @ phi.T + q
    big = transition(2.0, 3, 1)
    one = big @ p0 @ big.T + substep_noise(q, 2.0, 0.1, 3, 1)
    np.testing.assert_allclose(one, p, rtol=1e-13)


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: transition(-0.1, 2, 1), r"`dt` must be >= 0, found -0.1"),
        (lambda: transition(0.1, 2, -1), r"`degree` must be >= 0"),
        (lambda: transition(math.nan, 2, 1), r"`dt` must be >= 0, found nan"),
        (lambda: white_noise_acceleration(1.0, 0.1, 2, 0), r"`degree` must be >= 1"),
        (lambda: white_noise_acceleration(-1.0, 0.1, 2, 1), r"`q_tilde` must be >= 0"),
        (lambda: scaled_sample_noise(np.eye(2), 0.1, 0.0), r"`ts_nominal` must be > 0"),
        (lambda: scaled_sample_noise(np.ones(3), 0.1, 0.1), r"`q_sample` must be a square"),
        (lambda: substep_noise(np.eye(4), 0.25, 0.1, 2, 1), r"not a multiple of the sub-step"),
        (lambda: substep_noise(np.eye(3), 0.2, 0.1, 2, 1), r"`q_step` must have shape \(4, 4\)"),
    ],
    ids=["dt", "degree", "nan", "wna-degree", "q-tilde", "ts", "q-shape", "multiple", "q-step"],
)
def test_bad_arguments_are_one_line_errors(call, message):
    with pytest.raises(ValueError, match=message):
        call()
