"""Spec 06 §1.1: tracker kinematics, the attitude kept a rotation over long runs."""

import numpy as np
import pytest
from scipy.linalg import expm

from etcsim.dec.kinematics import reorthonormalise
from tests.dec.reference import attitude_step, position_rate, rotation_2d, skew


def test_rodrigues_step_is_the_matrix_exponential(rng):
    for _ in range(5):
        omega, h = rng.normal(size=3), 0.05
        r0 = reorthonormalise(rng.normal(size=(3, 3)))
        assert np.allclose(attitude_step(r0, omega, h), r0 @ expm(h * skew(omega)), atol=1e-13)
    assert np.allclose(attitude_step(np.eye(3), np.zeros(3), 0.1), np.eye(3))


def test_the_attitude_stays_a_rotation(rng):
    """||R^T R - I|| after 20 000 steps with varying rates stays at rounding level."""
    rotation = np.eye(3)
    for _ in range(20_000):
        rotation = attitude_step(rotation, rng.normal(size=3), 0.01)
    assert np.linalg.norm(rotation.T @ rotation - np.eye(3)) < 1e-13
    assert np.linalg.det(rotation) == pytest.approx(1.0, abs=1e-13)


def test_reorthonormalise_gives_the_nearest_proper_rotation(rng):
    r0 = attitude_step(np.eye(3), [0.3, -0.2, 0.5], 1.0)
    noisy = r0 + 1e-6 * rng.normal(size=(3, 3))
    fixed = reorthonormalise(noisy)
    assert np.allclose(fixed.T @ fixed, np.eye(3), atol=1e-14)
    assert np.linalg.norm(fixed - r0) < 1e-5
    assert np.linalg.det(reorthonormalise(-np.eye(3))) == pytest.approx(1.0)


def test_planar_motion_matches_the_2d_unicycle():
    """Yaw only (omega_1 = omega_2 = 0): the 3-D velocity is the 2-D one, psi' = omega_3."""
    psi, v1, w3, h = 0.3, 1.5, 0.2, 0.5
    r3 = attitude_step(np.eye(3), [0.0, 0.0, w3], psi / w3)
    assert np.allclose(r3[:2, :2], rotation_2d(psi), atol=1e-14)
    assert np.allclose(position_rate(r3, v1)[:2], position_rate(rotation_2d(psi), v1))
    heading = np.array([np.cos(psi), np.sin(psi)])
    assert np.allclose(position_rate(rotation_2d(psi), v1), v1 * heading)
    later = attitude_step(r3, [0.0, 0.0, w3], h)
    assert np.allclose(later[:2, :2], rotation_2d(psi + w3 * h), atol=1e-14)
