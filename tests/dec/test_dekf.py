"""Spec 06 §5: the DEKF steps in information form (U3, U4) and the fusion rule (6.42)."""

import numpy as np
import pytest

from etcsim.dec.dekf import fuse, local_correction, predict_information
from etcsim.estimation.gaussian import Estimate, Information, from_information, to_information
from etcsim.estimation.motion import substep_noise, transition

Q_2D = 1e-3 * np.diag([1.0, 1.0, 0.1, 0.1])


def _covariance_ekf_step(x, p_cov, y, p, v):
    """Covariance-form EKF update of a range (spec 06 §5.2 DERIVED), written independently."""
    diff = x[:2] - p
    h = np.linalg.norm(diff)
    c = np.concatenate([diff / h, [0.0, 0.0]])
    s = c @ p_cov @ c + 1.0 / v
    k = p_cov @ c / s
    return x + k * (y - h), p_cov - np.outer(k, c @ p_cov)


def test_u3_information_form_equals_covariance_form(rng):
    """U3: N = 1, Alg. 6.1 against a covariance-form EKF on the same ranges, to 1e-9."""
    f, q = transition(2.0, 2, 1), substep_noise(Q_2D, 2.0, 0.1, 2, 1)
    x, p_cov = np.array([5.0, -3.0, 0.2, 0.1]), np.diag([25.0, 25.0, 1.0, 1.0])
    info = to_information(Estimate(0.0, x, p_cov))
    truth = np.array([8.0, -1.0, 0.3, 0.2])
    for k in range(30):
        p = 15.0 * np.array([np.cos(0.2 * k), np.sin(0.2 * k)])
        y = np.linalg.norm(p - truth[:2]) + 0.5 * rng.standard_normal()
        info = local_correction(info, y, p, 4.0, 2)
        x, p_cov = _covariance_ekf_step(x, p_cov, y, p, 4.0)
        est = from_information(info)
        assert np.allclose(est.mean, x, rtol=1e-9, atol=1e-9)
        assert np.allclose(est.cov, p_cov, rtol=1e-9, atol=1e-12)
        info = fuse([info], [1.0])
        info = predict_information(info, f, q, 2.0)
        x, p_cov = f @ x, f @ p_cov @ f.T + q
        truth = f @ truth


def test_u4_information_prediction_is_the_covariance_prediction(rng):
    """U4: (6.43) equals F P F^T + Q and x+ = F x, to 1e-9 relative."""
    a = rng.normal(size=(4, 4))
    est = Estimate(4.0, rng.normal(size=4), a @ a.T + np.eye(4))
    f, q = transition(2.0, 2, 1), substep_noise(Q_2D, 2.0, 0.1, 2, 1)
    out = from_information(predict_information(to_information(est), f, q, 2.0))
    assert out.t == 6.0
    assert np.allclose(out.cov, f @ est.cov @ f.T + q, rtol=1e-9)
    assert np.allclose(out.mean, f @ est.mean, rtol=1e-9)


def test_fusion_is_a_convex_combination():
    """Equal pairs fuse to themselves; weights must be positive and sum to 1."""
    pair = Information(2.0, np.array([1.0, 2.0]), np.array([[2.0, 0.5], [0.5, 1.0]]))
    other = Information(2.0, np.array([0.0, 1.0]), np.eye(2))
    same = fuse([pair, pair], [0.5, 0.5])
    assert np.allclose(same.vector, pair.vector) and np.allclose(same.matrix, pair.matrix)
    mixed = fuse([pair, other], [0.5, 0.5])
    assert np.allclose(mixed.matrix, 0.5 * (pair.matrix + other.matrix))
    with pytest.raises(ValueError, match="sum to 1"):
        fuse([pair, other], [0.5, 0.6])
    with pytest.raises(ValueError, match="different epochs"):
        fuse([pair, Information(4.0, other.vector, other.matrix)], [0.5, 0.5])


def test_depth_offset_enters_the_range():
    """Remark 6.3: with h_z the predicted range is sqrt(||q - p||^2 + h_z^2)."""
    prior = to_information(Estimate(0.0, np.array([3.0, 4.0, 0.0, 0.0]), np.eye(4)))
    exact = local_correction(prior, 13.0, np.zeros(2), 1.0, 2, depth_offset=12.0)
    # y equals the predicted slant range 13: the mean does not move.
    assert np.allclose(from_information(exact).mean, [3.0, 4.0, 0.0, 0.0], atol=1e-12)
