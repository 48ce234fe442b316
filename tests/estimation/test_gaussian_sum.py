"""The Gaussian-sum start: its split keeps the prior's moments, one component is the plain EKF,
weights follow the innovation likelihoods, the reduction prunes and merges, and from a prior on
the wrong side of two trackers it finds the target where the EKF takes the mirror point."""

import math

import numpy as np
import pytest

from etcsim.estimation.gaussian import Estimate
from etcsim.estimation.gaussian_sum import (
    GaussianSumFilter,
    Mixture,
    hermite_split,
    log_likelihood,
    split_gaussian,
)
from etcsim.estimation.range_array import RangeArrayEKF
from etcsim.estimation.ranges import slant_range

# Model B with correlated position and velocity, so the regression shift G = P_xq P_qq^-1 and
# the rotation of the principal axes both matter.
_COV_B = np.array(
    [
        [200.0, 30.0, 4.0, -1.0],
        [30.0, 120.0, 0.5, 2.0],
        [4.0, 0.5, 0.5, 0.1],
        [-1.0, 2.0, 0.1, 0.4],
    ]
)


def _ekf(model="B"):
    return RangeArrayEKF(model, 0.5, 1e-4, 1e-5, 2.0)


@pytest.mark.parametrize("points", [2, 3, 4, 5])
def test_the_hermite_split_of_the_standard_normal_has_unit_variance(points):
    """sum w_i = 1, sum w_i mu_i = 0 and s^2 + sum w_i mu_i^2 = 1, to 1e-14."""
    mu, w = hermite_split(points, 0.4)
    assert np.all(w > 0) and w.sum() == pytest.approx(1.0, abs=1e-14)
    assert abs(w @ mu) < 1e-14
    assert 0.4**2 + w @ mu**2 == pytest.approx(1.0, abs=1e-14)


@pytest.mark.parametrize("points", [2, 3, 5], ids=["2x2", "3x3", "5x5"])
def test_the_split_keeps_the_mean_and_covariance_of_the_prior(points):
    """points^2 components on the position; mixture moments equal N(m, P) to 1e-12, every
    component covariance positive definite, the split only moving along the regression on q."""
    prior = Estimate(4.0, [-25.0, -20.0, -0.2, 0.75], _COV_B)
    mix = split_gaussian(prior, points, 0.5)
    assert len(mix) == points**2 and mix.t == mix.t0 == 4.0
    moments = mix.moments()
    np.testing.assert_allclose(moments.mean, prior.mean, rtol=0, atol=1e-12)
    np.testing.assert_allclose(moments.cov, prior.cov, rtol=0, atol=1e-12)
    g = np.linalg.solve(_COV_B[:2, :2], _COV_B[:2, :]).T
    for c in mix.components:
        assert np.linalg.eigvalsh(c.cov)[0] > 0.0
        shift = c.mean - prior.mean
        np.testing.assert_allclose(shift, g @ shift[:2], rtol=0, atol=1e-12)
        np.testing.assert_allclose(c.cov[:2, :2], 0.25 * _COV_B[:2, :2], rtol=1e-12)


def test_one_component_is_the_plain_ekf():
    """points = 1: predict, update and reduce give the EKF's estimate to 1e-12 over 20 steps."""
    ekf = _ekf()
    gsf = GaussianSumFilter(ekf, points=1)
    est = Estimate(0.0, [-25.0, -20.0, -0.2, 0.75], _COV_B)
    mix = gsf.split(est)
    assert len(mix) == 1 and mix.components[0] is est
    rng = np.random.default_rng(3)
    for k in range(1, 21):
        t = 2.0 * k
        positions = np.array([[-50.0 + k, 0.0], [40.0, -30.0 + k]])
        y = ekf.measurement(t, 40.0 + rng.normal(size=2), positions, [-5.0, -5.0])
        est = ekf.update(ekf.predict(est, t), y).estimate
        mix = gsf.reduce(gsf.update(gsf.predict(mix, t), y))
        assert len(mix) == 1 and gsf.settled(mix)
        np.testing.assert_allclose(mix.leading.mean, est.mean, rtol=0, atol=1e-12)
        np.testing.assert_allclose(mix.leading.cov, est.cov, rtol=0, atol=1e-12)


def test_the_weights_follow_the_innovation_likelihoods():
    """w_j+ = w_j N(nu_j; 0, S_j) / sum, with N written out through det and inverse, to 1e-12;
    each component is its own EKF update."""
    ekf = _ekf("A")
    comps = (
        Estimate(2.0, [0.0, 10.0], 4.0 * np.eye(2)),
        Estimate(2.0, [0.0, -10.0], np.diag([9.0, 1.0])),
        Estimate(2.0, [8.0, 0.0], np.eye(2)),
    )
    mix = Mixture([0.5, 0.3, 0.2], comps, 0.0)
    y = ekf.measurement(2.0, [31.0, 27.0], [[-30.0, 0.0], [25.0, -5.0]], [-5.0, -8.0])
    got = GaussianSumFilter(ekf).update(mix, y)
    expected = []
    for w, c in zip(mix.weights, comps, strict=True):
        upd = ekf.update(c, y)
        nu, s = upd.innovation, upd.innovation_cov
        density = math.exp(-0.5 * nu @ np.linalg.inv(s) @ nu) / math.sqrt(
            np.linalg.det(2 * math.pi * s)
        )
        assert log_likelihood(nu, s) == pytest.approx(math.log(density), rel=1e-12)
        expected.append(w * density)
    np.testing.assert_allclose(got.weights, np.array(expected) / sum(expected), rtol=1e-12)
    for c, u in zip(got.components, comps, strict=True):
        np.testing.assert_array_equal(c.mean, ekf.update(u, y).estimate.mean)


def test_a_likelihood_that_underflows_gives_weight_0_and_the_reduction_drops_it():
    """A component whose predicted range is 37 m off a 0.5 m range (chi^2 about 5000) gets
    weight exactly 0, not an error; `reduce` then leaves the other alone, with weight 1."""
    ekf = _ekf("A")
    gsf = GaussianSumFilter(ekf, prune=0.0)
    small = 0.01 * np.eye(2)
    comps = (Estimate(2.0, [0.0, 0.0], small), Estimate(2.0, [60.0, 0.0], small))
    y = ekf.measurement(2.0, [30.0], [[0.0, 30.0]], [0.0])
    got = gsf.update(Mixture([0.5, 0.5], comps, 0.0), y)
    assert got.weights[1] == 0.0 and got.weights[0] == 1.0
    out = gsf.reduce(got)
    assert len(out) == 1 and out.weights[0] == 1.0 and gsf.settled(out)


def test_a_late_measurement_leaves_the_mixture_and_a_skipped_component_keeps_its_standing():
    """Late: weights and components unchanged. A component with a tracker on its mean (the
    EKF's degenerate guard) is not updated and takes the best likelihood of the others."""
    ekf = _ekf("A")
    gsf = GaussianSumFilter(ekf)
    comps = (Estimate(2.0, [0.0, 0.0], np.eye(2)), Estimate(2.0, [30.0, 0.0], np.eye(2)))
    mix = Mixture([0.4, 0.6], comps, 0.0)
    late = gsf.update(mix, ekf.measurement(1.0, [30.0], [[0.0, 0.0]], [0.0]))
    np.testing.assert_array_equal(late.weights, mix.weights)
    # Tracker on component 0's mean: degenerate there; component 1 is 30 m away, range 30 m.
    got = gsf.update(mix, ekf.measurement(2.0, [30.0], [[0.0, 0.0]], [0.0]))
    assert got.components[0] is comps[0]
    np.testing.assert_allclose(got.weights, mix.weights, rtol=1e-12)


def test_the_reduction_prunes_light_and_merges_close_components():
    """Below `prune` dropped; within the squared Mahalanobis distance `merge` of the heaviest
    merged by moment matching; a distant one kept; one left is settled."""
    a = Estimate(0.0, [0.0, 0.0], np.eye(2))
    b = Estimate(0.0, [1.0, 0.0], np.eye(2))  # distance^2 1 from a
    c = Estimate(0.0, [30.0, 0.0], np.eye(2))
    d = Estimate(0.0, [0.0, 30.0], np.eye(2))
    gsf = GaussianSumFilter(_ekf("A"), prune=1e-3, merge=4.0, window=10.0)
    out = gsf.reduce(Mixture([0.5, 0.3, 0.2 - 1e-4, 1e-4], (a, b, c, d), 0.0))
    assert len(out) == 2 and not gsf.settled(out)
    np.testing.assert_allclose(out.weights, np.array([0.8, 0.2 - 1e-4]) / (1 - 1e-4))
    merged = Mixture([0.5 / 0.8, 0.3 / 0.8], (a, b), 0.0).moments()
    np.testing.assert_allclose(out.components[0].mean, merged.mean, rtol=1e-12)
    np.testing.assert_allclose(out.components[0].cov, merged.cov, rtol=1e-12)
    assert out.components[1] is c
    assert gsf.settled(gsf.reduce(Mixture([1 - 1e-4, 1e-4], (a, c), 0.0)))
    later = Mixture([0.5, 0.5], tuple(Estimate(10.0, e.mean, e.cov) for e in (a, c)), 0.0)
    assert gsf.settled(later)  # window


def test_bad_settings_and_mixtures_raise():
    ekf = _ekf("A")
    a = Estimate(0.0, [0.0, 0.0], np.eye(2))
    with pytest.raises(ValueError, match="sum to 1"):
        Mixture([0.5, 0.4], (a, a), 0.0)
    with pytest.raises(ValueError, match="2 weights for 1"):
        Mixture([0.5, 0.5], (a,), 0.0)
    with pytest.raises(ValueError, match=r"`scale` must be in \(0, 1\)"):
        GaussianSumFilter(ekf, points=3, scale=1.0)
    with pytest.raises(ValueError, match="`points` must be >= 1"):
        GaussianSumFilter(ekf, points=0)


def _mirror(point, a, b):
    """`point` reflected in the line through a and b."""
    d = (b - a) / np.linalg.norm(b - a)
    r = point - a
    return a + 2 * (r @ d) * d - r


def test_from_a_prior_beyond_the_trackers_line_it_finds_the_target_the_ekf_mirrors():
    """Two trackers range a still target (model A, u = 0) while they drive; the prior lies on
    the other side of their line. The EKF's first update lands near the mirror intersection and
    is still more than 10 m off after 40 s; the Gaussian sum's leading component is within 1 m
    by then."""
    ekf = RangeArrayEKF("A", 0.5, 1e-6, 1e-5, 2.0)
    gsf = GaussianSumFilter(ekf, points=3, scale=0.5)
    truth = np.array([5.0, -5.0])
    prior = Estimate(0.0, [-25.0, -20.0], 200.0 * np.eye(2))
    rng = np.random.default_rng(11)
    est, mix = prior, None
    for k in range(1, 21):
        t = 2.0 * k
        trackers = np.array([[-50.0 + 0.5 * t, 0.0], [40.0, -30.0 + 0.5 * t]])
        d = slant_range(trackers, truth, np.array([-5.0, -5.0]))
        y = ekf.measurement(t, d + 0.5 * rng.standard_normal(2), trackers, [-5.0, -5.0])
        est = ekf.update(ekf.predict(est, t, [0.0, 0.0]), y).estimate
        pred = gsf.split(ekf.predict(prior, t, [0.0, 0.0])) if mix is None else mix
        mix = gsf.reduce(gsf.update(gsf.predict(pred, t, [0.0, 0.0]), y))
        if k == 1:
            mirror = _mirror(truth, trackers[0], trackers[1])
            assert np.linalg.norm(est.mean - mirror) < 5.0 < np.linalg.norm(est.mean - truth)
    assert np.linalg.norm(est.mean - truth) > 10.0
    assert np.linalg.norm(mix.leading.mean - truth) < 1.0
