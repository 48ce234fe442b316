r"""A Gaussian-sum start for an EKF whose first posterior is multimodal (beyond spec 05 §5.2).

Two ranges fix a target at one of the two intersections of their circles, mirror images in the
line through the trackers; one range fixes it on a circle. The EKF of spec 05 §5.2 linearises at
the prior mean and so follows whichever intersection lies nearer it, however far the truth is
(Sim 2-B, seed 2: 27 m off for about 240 s). The Gaussian-sum filter (Alspach and Sorenson,
IEEE TAC 17(4), 1972) runs one EKF per component of a mixture instead,

.. math::

    p(x) = \sum_j w_j\, \mathcal N(x; m_j, P_j), \qquad
    w_j^+ \propto w_j\, \mathcal N(\nu_j; 0, S_j),

each component predicted and updated by the unchanged EKF (the KF equations of spec 05 §5.2,
`etcsim.estimation.kalman`), its weight multiplied by the likelihood of its own innovation
nu_j = y - h(m_j^-) with S_j = H_j P_j^- H_j^T + R. The mixture is reduced after each update as
Vo and Ma (IEEE TSP 54(11), 2006, Table II) reduce theirs: components of weight below `prune`
are dropped, and those within the squared Mahalanobis distance `merge` of the heaviest are
merged into one by moment matching, until none is left. Once one component remains, or `window`
seconds after the split, the mixture is given up for its leading component, an ordinary EKF
estimate from then on.

The split (`split_gaussian`) replaces the marginal of the position part by its Gauss-Hermite
quadrature: N(0, 1) = N(0, 1 - s^2) * N(0, s^2) per principal axis, the first factor replaced by
its ``points``-node rule. For ``points`` >= 2 the rule integrates x^2 exactly, so the mixture has
exactly the prior's mean and covariance; the other coordinates are shifted along their
regression on the position, so every component covariance stays positive definite. One point is
the prior itself, and the filter is then the plain EKF.

Every function here is pure: a `Mixture` is immutable and `GaussianSumFilter`, like the KF, keeps
no state.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from etcsim.estimation.gaussian import Estimate, symmetrise
from etcsim.estimation.kalman import ExtendedKalmanFilter, Measurement

__all__ = ["GaussianSumFilter", "Mixture", "hermite_split", "log_likelihood", "split_gaussian"]

_WEIGHT_RTOL = 1e-9


@dataclass(frozen=True, slots=True, eq=False)
class Mixture:
    r"""A Gaussian mixture sum_j w_j N(m_j, P_j) at one time, split from one Gaussian at `t0`.

    Parameters
    ----------
    weights : array_like, shape (J,)
        w_j >= 0, summing to 1 (to 1e-9; stored normalised). A weight is 0 where its likelihood
        underflowed; `GaussianSumFilter.reduce` drops it.
    components : tuple of Estimate
        The J components, all at the same time.
    t0 : float
        When the mixture was split from one Gaussian (its provenance, for `window`), s.
    """

    weights: np.ndarray
    components: tuple[Estimate, ...]
    t0: float

    def __post_init__(self) -> None:
        w = np.array(self.weights, dtype=float)
        comps = tuple(self.components)
        if w.ndim != 1 or w.size != len(comps) or w.size == 0:
            raise ValueError(f"{w.size} weights for {len(comps)} mixture components")
        if not np.all(np.isfinite(w)) or np.any(w < 0.0):
            raise ValueError(f"mixture weights must be finite and >= 0, found {w}")
        if abs(w.sum() - 1.0) > _WEIGHT_RTOL:
            raise ValueError(f"mixture weights must sum to 1, found {w.sum():.12g}")
        t = comps[0].t
        if any(c.t != t for c in comps) or any(c.dim != comps[0].dim for c in comps):
            raise ValueError(f"mixture components at different times or dimensions at t={t:.12g}")
        w = w / w.sum()
        w.flags.writeable = False
        object.__setattr__(self, "weights", w)
        object.__setattr__(self, "components", comps)
        object.__setattr__(self, "t0", float(self.t0))

    @property
    def t(self) -> float:
        """The components' time, s."""
        return self.components[0].t

    def __len__(self) -> int:
        return len(self.components)

    @property
    def leading(self) -> Estimate:
        """The component of largest weight (the first of equal ones)."""
        return self.components[int(np.argmax(self.weights))]

    def moments(self) -> Estimate:
        """The mixture's mean sum w_j m_j and covariance sum w_j (P_j + (m_j - m)(m_j - m)^T)."""
        means = np.array([c.mean for c in self.components])
        mean = self.weights @ means
        d = means - mean
        cov = sum(w * c.cov for w, c in zip(self.weights, self.components, strict=True))
        return Estimate(self.t, mean, symmetrise(cov + (self.weights[:, None] * d).T @ d))


def hermite_split(points: int, scale: float) -> tuple[np.ndarray, np.ndarray]:
    r"""N(0, 1) as sum_i w_i N(mu_i, s^2): mu_i = sqrt(1 - s^2) xi_i, (xi_i, w_i) Gauss-Hermite.

    The nodes and weights of the ``points``-node Gauss-Hermite rule of the standard normal
    integrate polynomials up to degree 2 points - 1 exactly, so for ``points`` >= 2 the mixture
    has mean 0 and variance s^2 + (1 - s^2) = 1.

    Parameters
    ----------
    points : int
        Nodes, >= 2.
    scale : float
        The components' standard deviation s, in (0, 1).

    Returns
    -------
    means : ndarray, shape (points,)
    weights : ndarray, shape (points,)
        Positive, summing to 1.
    """
    if points < 2:
        raise ValueError(f"`points` of a split must be >= 2, found {points}")
    if not 0.0 < scale < 1.0:
        raise ValueError(f"`scale` of a split must be in (0, 1), found {scale}")
    nodes, weights = np.polynomial.hermite_e.hermegauss(points)
    return math.sqrt(1.0 - scale**2) * nodes, weights / weights.sum()


def split_gaussian(est: Estimate, points: int, scale: float, dims: int = 2) -> Mixture:
    r"""N(m, P) as a mixture with the same mean and covariance, split along its first `dims`.

    With P_qq = V diag(lambda) V^T the block of the first `dims` coordinates q and
    G = P_{xq} P_qq^-1 the regression of the state on q, the components are the tensor grid

    .. math::

        \delta_q = V \Lambda^{1/2} \mu_{i_1 \dots i_d}, \quad m_j = m + G \delta_q, \quad
        P_j = P - (1 - s^2)\, G P_{qq} G^\top, \quad w_j = \prod_k w_{i_k}

    of the 1-D split `hermite_split` on each principal axis of q (points^dims components).
    sum w_j m_j = m and sum w_j (P_j + (m_j - m)(m_j - m)^T) = P exactly; P_j is s^2 G P_qq G^T
    plus the conditional covariance of x given q, so positive definite.

    Parameters
    ----------
    est : Estimate
        N(m, P), with ``est.dim`` >= `dims`.
    points : int
        Nodes per principal axis; 1 gives the one component `est` itself.
    scale : float
        s in (0, 1): each component's standard deviation along a principal axis of q, as a
        fraction of the prior's (ignored for one point).
    dims : int
        How many leading coordinates are split (the position q: 2).

    Returns
    -------
    Mixture
        Split at ``est.t``.
    """
    if points == 1:
        return Mixture(np.ones(1), (est,), est.t)
    if not 1 <= dims <= est.dim:
        raise ValueError(f"`dims` must be in [1, {est.dim}], found {dims}")
    mu, w = hermite_split(points, scale)
    p = est.cov
    p_qq = p[:dims, :dims]
    lam, v = np.linalg.eigh(p_qq)
    g = np.linalg.solve(p_qq, p[:dims, :]).T  # P_xq P_qq^-1, shape (n, dims)
    cov = symmetrise(p - (1.0 - scale**2) * (g @ p_qq @ g.T))
    grid = np.array(list(itertools.product(range(points), repeat=dims)))
    deltas = (mu[grid] * np.sqrt(lam)) @ v.T  # rows delta_q = V Lambda^1/2 mu
    weights = np.prod(w[grid], axis=1)
    comps = tuple(Estimate(est.t, est.mean + g @ d, cov) for d in deltas)
    return Mixture(weights, comps, est.t)


def log_likelihood(innovation: np.ndarray, cov: np.ndarray) -> float:
    """ln N(nu; 0, S) = -(nu^T S^-1 nu + ln det(2 pi S)) / 2, through the Cholesky factor of S.

    Parameters
    ----------
    innovation : ndarray, shape (m,)
    cov : ndarray, shape (m, m)
        S, symmetric positive definite.
    """
    chol = np.linalg.cholesky(cov)
    z = np.linalg.solve(chol, innovation)
    return -0.5 * (float(z @ z) + innovation.size * math.log(2.0 * math.pi)) - float(
        np.sum(np.log(np.diag(chol)))
    )


class GaussianSumFilter:
    """A bank of one EKF's components with likelihood weights (see the module docstring).

    Life cycle: `split` a Gaussian into a `Mixture`; then per step `predict` it, `update` it with
    a measurement and `reduce` it; once `settled`, use its ``leading`` component as a plain EKF
    estimate.

    Parameters
    ----------
    ekf : ExtendedKalmanFilter
        The filter every component runs.
    points : int
        Gauss-Hermite nodes per principal axis of the split (1: the plain EKF).
    scale : float
        s in (0, 1), the components' standard deviation as a fraction of the prior's.
    prune : float
        Components whose weight falls below it are dropped, in [0, 1).
    merge : float
        Squared Mahalanobis distance within which components merge, >= 0.
    window : float or None
        Seconds after the split when the mixture gives way to its leading component; None: only
        once one component is left.
    dims : int
        The leading coordinates that are split (the position: 2).
    """

    def __init__(
        self,
        ekf: ExtendedKalmanFilter,
        points: int = 3,
        scale: float = 0.5,
        prune: float = 1e-6,
        merge: float = 4.0,
        window: float | None = None,
        dims: int = 2,
    ) -> None:
        if points < 1:
            raise ValueError(f"`points` must be >= 1, found {points}")
        if points > 1 and not 0.0 < scale < 1.0:
            raise ValueError(f"`scale` must be in (0, 1), found {scale}")
        if not 0.0 <= prune < 1.0:
            raise ValueError(f"`prune` must be in [0, 1), found {prune}")
        if not merge >= 0.0:
            raise ValueError(f"`merge` must be >= 0, found {merge}")
        if window is not None and not window >= 0.0:
            raise ValueError(f"`window` must be >= 0, found {window}")
        self.ekf, self.points, self.scale, self.dims = ekf, int(points), float(scale), int(dims)
        self.prune, self.merge, self.window = float(prune), float(merge), window

    def split(self, est: Estimate) -> Mixture:
        """`split_gaussian` of `est` with this filter's points, scale and dims."""
        return split_gaussian(est, self.points, self.scale, self.dims)

    def predict(self, mix: Mixture, t: float, u: np.ndarray | None = None) -> Mixture:
        """Each component predicted to `t` with input `u` (`KalmanFilter.predict`); weights kept."""
        comps = tuple(self.ekf.predict(c, t, u) for c in mix.components)
        return Mixture(mix.weights, comps, mix.t0)

    def update(self, mix: Mixture, y: Measurement) -> Mixture:
        """Every component updated with `y`, its weight times N(nu_j; 0, S_j), renormalised.

        A component whose update was skipped (``degenerate``: a tracker on its mean) keeps the
        largest likelihood of the others, so it loses no weight for want of a linearisation; a
        late `y` leaves the mixture as it was.
        """
        updates = [self.ekf.update(c, y) for c in mix.components]
        logs = np.array(
            [
                log_likelihood(u.innovation, u.innovation_cov) if u.applied else -math.inf
                for u in updates
            ]
        )
        if not np.any(np.isfinite(logs)):
            return Mixture(mix.weights, tuple(u.estimate for u in updates), mix.t0)
        logs[~np.isfinite(logs)] = np.max(logs[np.isfinite(logs)])
        with np.errstate(divide="ignore"):  # a weight already 0 stays 0
            logw = np.log(mix.weights) + logs
        w = np.exp(logw - logw.max())
        return Mixture(w / w.sum(), tuple(u.estimate for u in updates), mix.t0)

    def reduce(self, mix: Mixture) -> Mixture:
        """Prune below `prune` (and every weight 0), then merge around the heaviest (Vo and
        Ma 2006, Table II).

        Repeatedly: take the heaviest component j left, merge every component i left with
        (m_i - m_j)^T P_i^-1 (m_i - m_j) <= `merge` into one by moment matching, and remove
        them (j always joins its own group). The result is renormalised.
        """
        keep = np.flatnonzero((mix.weights >= self.prune) & (mix.weights > 0.0))
        if keep.size == 0:
            keep = np.array([int(np.argmax(mix.weights))])
        left = [int(i) for i in keep]
        weights, comps = [], []
        while left:
            j = max(left, key=lambda i: (mix.weights[i], -i))
            mj = mix.components[j].mean
            group = [i for i in left if _mahalanobis2(mix.components[i], mj) <= self.merge]
            sub = Mixture(
                mix.weights[group] / mix.weights[group].sum(),
                tuple(mix.components[i] for i in group),
                mix.t0,
            )
            weights.append(float(mix.weights[group].sum()))
            comps.append(sub.components[0] if len(group) == 1 else sub.moments())
            left = [i for i in left if i not in group]
        w = np.array(weights)
        return Mixture(w / w.sum(), tuple(comps), mix.t0)

    def settled(self, mix: Mixture) -> bool:
        """Whether the mixture gives way to its leading component: one left, or past `window`."""
        return len(mix) == 1 or (self.window is not None and mix.t - mix.t0 >= self.window)


def _mahalanobis2(est: Estimate, x: np.ndarray) -> float:
    """(m - x)^T P^-1 (m - x) of `est` = N(m, P), by a Cholesky solve."""
    z = np.linalg.solve(np.linalg.cholesky(est.cov), est.mean - x)
    return float(z @ z)
