"""Spec 06 §2.2-§3.3: S-T curves, the input matrix Delta (U2) and the kinematic law."""

import numpy as np
import pytest
from scipy.linalg import expm

from etcsim.dec.control import input_matrix, right_inverse
from etcsim.dec.st_curves import StCurve
from tests.dec.reference import desired, kinematic_law, position_error, skew


def test_u2_delta_values_and_right_inverse():
    """U2: epsilon = [-0.5, 0] gives diag(1, 0.5); [-1, -1, 0] the §3.2 matrix, det 2."""
    assert np.array_equal(input_matrix([-0.5, 0.0]), np.diag([1.0, 0.5]))
    delta = input_matrix([-1.0, -1.0, 0.0])
    expected = [[1, 0, 0, -1], [0, 0, 0, 1], [0, 1, -1, 0]]
    assert np.array_equal(delta, expected)
    assert np.array_equal(delta @ delta.T, [[2, -1, 0], [-1, 1, 0], [0, 0, 2]])
    assert np.linalg.det(delta @ delta.T) == pytest.approx(2.0, rel=1e-12)
    for d in (input_matrix([-0.5, 0.0]), delta, input_matrix([0.3, -0.7, 1.1])):
        assert np.allclose(d @ right_inverse(d), np.eye(len(d)), atol=1e-12)


@pytest.mark.parametrize("epsilon", [[-0.5, 0.2], [-1.0, -1.0, 0.0], [0.3, -0.7, 1.1]])
def test_delta_is_the_body_velocity_identity(epsilon, rng):
    """[v1, 0, 0]^T - S(omega) epsilon = Delta u for random inputs (6.20)."""
    eps = np.array(epsilon)
    for _ in range(5):
        if eps.size == 2:
            v1, w3 = rng.normal(size=2)
            lhs = np.array([v1, 0.0]) - skew(w3) @ eps
            u = np.array([v1, w3])
        else:
            v1, *omega = rng.normal(size=4)
            lhs = np.array([v1, 0.0, 0.0]) - skew(omega) @ eps
            u = np.array([v1, *omega])
        assert np.allclose(input_matrix(eps) @ u, lhs, atol=1e-14)


def test_delta_needs_a_nonzero_first_look_ahead():
    """epsilon = [0, 1, 0] is "nonzero" yet makes Delta rank-deficient (spec 06 §3.1)."""
    with pytest.raises(ValueError, match="epsilon_1 != 0"):
        input_matrix([0.0, 1.0, 0.0])


def test_skew_is_the_cross_product_and_generates_rotations(rng):
    a, w = rng.normal(size=3), rng.normal(size=3)
    assert np.allclose(skew(w) @ a, np.cross(w, a))
    rotation = expm(skew(w))
    assert np.allclose(rotation.T @ rotation, np.eye(3), atol=1e-12)


@pytest.mark.parametrize(
    "curve", [StCurve((5.0, 5.0)), StCurve((5.0, 3.0, 2.0), phase=2 * np.pi / 3, c=2.0)]
)
def test_st_curve_tangent_is_the_derivative(curve):
    """r'(gamma) against a central difference; the 3-D phase enters sin(gamma/c + g0)."""
    for gamma in (0.0, 0.7, 4.0):
        h = 1e-6
        fd = (curve.position(gamma + h) - curve.position(gamma - h)) / (2 * h)
        assert np.allclose(curve.tangent(gamma), fd, atol=1e-8)
    if curve.dim == 3:
        assert curve.position(0.0)[2] == pytest.approx(2.0 * np.sin(2 * np.pi / 3))
    assert np.allclose(desired(curve, 0.3, [1.0] * curve.dim), curve.position(0.3) + 1.0)


def test_st_curve_refuses_bad_parameters():
    with pytest.raises(ValueError, match="`radii`"):
        StCurve((5.0, -1.0))
    with pytest.raises(ValueError, match="`c` must not be 0 or 1"):
        StCurve((1.0, 1.0, 1.0), c=1.0)


def test_the_law_zeroes_the_error_rate_on_the_path():
    """2-D, e_p = 0 and an exact target velocity: the law makes d e_p/dt = 0 (§3.2 dynamics)."""
    eps = np.array([-0.5, 0.0])
    delta = input_matrix(eps)
    curve, psi, omega_d = StCurve((10.0, 10.0)), 0.4, 0.05
    rotation = np.array([[np.cos(psi), -np.sin(psi)], [np.sin(psi), np.cos(psi)]])
    q, v, gamma = np.array([3.0, -2.0]), np.array([0.2, 0.1]), 1.1
    p = curve.position(gamma) + q + rotation @ eps  # e_p = 0
    e_p = position_error(rotation, p, curve.position(gamma), q, eps)
    assert np.allclose(e_p, 0.0, atol=1e-14)
    tangent = curve.tangent(gamma)
    u = kinematic_law(right_inverse(delta), rotation, tangent, omega_d, v, e_p, np.eye(2))
    e_dot = -skew(u[1]) @ e_p + delta @ u - rotation.T @ (curve.tangent(gamma) * omega_d + v)
    assert np.allclose(e_dot, 0.0, atol=1e-14)
