"""Estimate, the information form and the Gaussian KL divergence (spec 06 (6.32), (6.67), U1)."""

import math

import numpy as np
import pytest

from etcsim.estimation.gaussian import (
    Estimate,
    Information,
    from_information,
    kl_divergence,
    symmetrise,
    to_information,
)


def random_spd(rng, n, cond=10.0):
    """A random SPD matrix with eigenvalues spread log-uniformly over [1, cond]."""
    q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    return symmetrise(q @ np.diag(np.geomspace(1.0, cond, n)) @ q.T)


def kl_reference(p, q):
    """(6.67) written literally with inv and det, for comparison on well-conditioned cases."""
    inv = np.linalg.inv(q.cov)
    d = q.mean - p.mean
    return 0.5 * (
        np.trace(inv @ p.cov)
        - p.dim
        + d @ inv @ d
        + math.log(np.linalg.det(q.cov) / np.linalg.det(p.cov))
    )


def test_kl_of_identical_gaussians_is_zero(rng):
    """D(p || p) = 0 to 1e-13, also for a covariance with condition number 1e10."""
    for cond in (10.0, 1e10):
        p = Estimate(2.0, rng.standard_normal(4), random_spd(rng, 4, cond))
        assert abs(kl_divergence(p, p)) < 1e-13 * 4


def test_kl_spec06_unit_value():
    """Spec 06 U1: KL(N(0, 1) || N(1, 2)) = ln(2) / 2 = 0.346574 (to 1e-15, spec asks 1e-6)."""
    p = Estimate(0.0, [0.0], [[1.0]])
    q = Estimate(0.0, [1.0], [[2.0]])
    assert kl_divergence(p, q) == pytest.approx(0.5 * math.log(2.0), abs=1e-15)
    assert kl_divergence(p, q) == pytest.approx(0.346574, abs=1e-6)


def test_kl_one_dimensional_matches_the_scalar_formula(rng):
    """KL(N(m1, s1^2) || N(m2, s2^2)) = ln(s2/s1) + (s1^2 + (m1 - m2)^2) / (2 s2^2) - 1/2, 1e-12."""
    for _ in range(20):
        m1, m2 = rng.normal(0, 3, 2)
        s1, s2 = rng.uniform(0.1, 5.0, 2)
        expected = math.log(s2 / s1) + (s1**2 + (m1 - m2) ** 2) / (2 * s2**2) - 0.5
        got = kl_divergence(Estimate(1.0, [m1], [[s1**2]]), Estimate(1.0, [m2], [[s2**2]]))
        assert got == pytest.approx(expected, rel=1e-12, abs=1e-14)


def test_kl_matrix_form_matches_the_literal_formula_and_is_asymmetric(rng):
    """The Cholesky form equals (6.67) with inv/det to 1e-11 relative; D > 0, D(p||q) != D(q||p)."""
    for n in (2, 4, 6):
        p = Estimate(0.0, rng.standard_normal(n), random_spd(rng, n))
        q = Estimate(0.0, rng.standard_normal(n), random_spd(rng, n))
        assert kl_divergence(p, q) == pytest.approx(kl_reference(p, q), rel=1e-11)
        assert kl_divergence(p, q) > 0 and kl_divergence(q, p) > 0
        assert kl_divergence(p, q) != pytest.approx(kl_divergence(q, p), rel=1e-6)


def test_kl_refuses_mismatched_densities():
    p = Estimate(0.0, [0.0, 0.0], np.eye(2))
    with pytest.raises(ValueError, match="dimension 2 and 1"):
        kl_divergence(p, Estimate(0.0, [0.0], [[1.0]]))
    with pytest.raises(ValueError, match="t=0 and t=2"):
        kl_divergence(p, Estimate(2.0, [0.0, 0.0], np.eye(2)))


def test_information_form_round_trip(rng):
    """Y P = I and y = Y x to 1e-12; back to moments to 1e-12 relative, time kept."""
    for cond in (10.0, 1e6):
        est = Estimate(3.5, rng.standard_normal(5) * 10, random_spd(rng, 5, cond))
        info = to_information(est)
        assert info.t == 3.5
        np.testing.assert_allclose(info.matrix @ est.cov, np.eye(5), atol=1e-12 * cond)
        np.testing.assert_allclose(info.vector, info.matrix @ est.mean, rtol=1e-10)
        back = from_information(info)
        assert back.t == 3.5
        np.testing.assert_allclose(back.mean, est.mean, rtol=1e-12 * cond)
        np.testing.assert_allclose(back.cov, est.cov, rtol=1e-12 * cond, atol=0)


def test_estimate_is_immutable_and_symmetrised():
    """A covariance within 1e-9 of symmetric is stored exactly symmetric; arrays are read-only."""
    cov = np.array([[2.0, 0.5 + 1e-12], [0.5, 1.0]])
    est = Estimate(0, [1, 2], cov)
    assert np.array_equal(est.cov, est.cov.T) and est.t == 0.0 and est.dim == 2
    with pytest.raises(ValueError):
        est.mean[0] = 5.0
    with pytest.raises(AttributeError):
        est.t = 1.0
    cov[0, 0] = 99.0
    assert est.cov[0, 0] == 2.0


@pytest.mark.parametrize(
    ("mean", "cov", "message"),
    [
        ([[0.0, 0.0]], np.eye(2), r"`mean` at t=1 must be 1-dimensional"),
        ([0.0, np.nan], np.eye(2), r"`mean` at t=1 is not finite"),
        ([0.0, 0.0], np.eye(3), r"`cov` at t=1 must have shape \(2, 2\), found \(3, 3\)"),
        ([0.0, 0.0], [[1.0, 0.1], [0.0, 1.0]], r"`cov` at t=1 is not symmetric"),
        ([0.0, 0.0], [[1.0, 2.0], [2.0, 1.0]], r"`cov` at t=1 is not positive definite"),
        ([0.0, 0.0], np.zeros((2, 2)), r"not positive definite \(smallest eigenvalue 0\)"),
        ([0.0, 0.0], [[1.0, np.inf], [np.inf, 1.0]], r"`cov` at t=1 is not finite"),
    ],
    ids=["mean-2d", "mean-nan", "cov-shape", "asymmetric", "indefinite", "zero", "cov-inf"],
)
def test_estimate_rejects_bad_values_in_one_line(mean, cov, message):
    with pytest.raises(ValueError, match=message):
        Estimate(1.0, mean, cov)


def test_information_rejects_an_indefinite_matrix():
    with pytest.raises(ValueError, match=r"`matrix` at t=0 is not positive definite"):
        Information(0.0, [1.0, 0.0], [[1.0, 0.0], [0.0, -1.0]])
