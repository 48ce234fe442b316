"""Gaussian densities with their time: `Estimate`, the information form and the KL divergence.

Every covariance is checked once, when its value is built: finite, square, symmetric to within
1e-9 of its largest entry (then stored exactly symmetric) and positive definite (a Cholesky
factorisation exists). Everything downstream uses Cholesky factors and linear solves, never an
explicit inverse of a covariance.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "Estimate",
    "Information",
    "from_information",
    "kl_divergence",
    "symmetrise",
    "to_information",
]

_SYMMETRY_RTOL = 1e-9


def symmetrise(a: np.ndarray) -> np.ndarray:
    """Symmetric part (A + A^T) / 2 (spec 04 §7: symmetrise P after every step).

    Parameters
    ----------
    a : ndarray, shape (n, n)

    Returns
    -------
    ndarray, shape (n, n)
        Exactly symmetric.
    """
    a = np.asarray(a, dtype=float)
    return 0.5 * (a + a.T)


def _vector(name: str, value, t: float) -> np.ndarray:
    out = np.array(value, dtype=float)
    if out.ndim != 1:
        raise ValueError(f"`{name}` at t={t:.12g} must be 1-dimensional, found shape {out.shape}")
    if not np.all(np.isfinite(out)):
        raise ValueError(f"`{name}` at t={t:.12g} is not finite: {out}")
    return out


def _spd(name: str, value, n: int, t: float) -> np.ndarray:
    """A validated, exactly symmetric positive definite copy of `value`."""
    a = np.array(value, dtype=float)
    if a.shape != (n, n):
        raise ValueError(f"`{name}` at t={t:.12g} must have shape ({n}, {n}), found {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"`{name}` at t={t:.12g} is not finite")
    asym = float(np.max(np.abs(a - a.T)))
    if asym > _SYMMETRY_RTOL * float(np.max(np.abs(a))):
        raise ValueError(f"`{name}` at t={t:.12g} is not symmetric (max |A - A^T| = {asym:.3g})")
    a = symmetrise(a)
    try:
        np.linalg.cholesky(a)
    except np.linalg.LinAlgError:
        low = float(np.linalg.eigvalsh(a)[0])
        raise ValueError(
            f"`{name}` at t={t:.12g} is not positive definite (smallest eigenvalue {low:.3g})"
        ) from None
    return a


def _frozen(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


@dataclass(frozen=True, slots=True, eq=False)
class Estimate:
    """A Gaussian N(x, P) at time t (spec 04 §7, spec 06 §5.1; style C6), validated, immutable.

    Parameters
    ----------
    t : float
        Time the density refers to, in seconds.
    mean : array_like, shape (n,)
        Mean x.
    cov : array_like, shape (n, n)
        Covariance P, symmetric positive definite; stored exactly symmetric.

    Raises
    ------
    ValueError
        Naming the field, the time and what is wrong (shape, finiteness, symmetry, definiteness).
    """

    t: float
    mean: np.ndarray
    cov: np.ndarray

    def __post_init__(self) -> None:
        t = float(self.t)
        if not np.isfinite(t):
            raise ValueError(f"`t` of an estimate must be finite, found {self.t}")
        mean = _vector("mean", self.mean, t)
        cov = _spd("cov", self.cov, mean.size, t)
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "mean", _frozen(mean))
        object.__setattr__(self, "cov", _frozen(cov))

    @property
    def dim(self) -> int:
        """State dimension n."""
        return self.mean.size


@dataclass(frozen=True, slots=True, eq=False)
class Information:
    """The information pair of a Gaussian at time t: Y = P^-1 and y = P^-1 x (spec 06 (6.32)).

    Spec 06 writes Omega for Y and z for y. Immutable and validated like `Estimate`.

    Parameters
    ----------
    t : float
        Time the density refers to, in seconds.
    vector : array_like, shape (n,)
        Information vector y = P^-1 x.
    matrix : array_like, shape (n, n)
        Information matrix Y = P^-1, symmetric positive definite.
    """

    t: float
    vector: np.ndarray
    matrix: np.ndarray

    def __post_init__(self) -> None:
        t = float(self.t)
        if not np.isfinite(t):
            raise ValueError(f"`t` of an information pair must be finite, found {self.t}")
        vector = _vector("vector", self.vector, t)
        matrix = _spd("matrix", self.matrix, vector.size, t)
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "vector", _frozen(vector))
        object.__setattr__(self, "matrix", _frozen(matrix))


def _inverse_and_solve(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(A^-1, A^-1 b) for symmetric positive definite A through its Cholesky factor A = L L^T."""
    linv = np.linalg.solve(np.linalg.cholesky(a), np.eye(len(a)))
    return symmetrise(linv.T @ linv), linv.T @ (linv @ b)


def to_information(est: Estimate) -> Information:
    """Information form (spec 06 (6.32)): Y = P^-1, y = P^-1 x, by Cholesky solves.

    Parameters
    ----------
    est : Estimate

    Returns
    -------
    Information
        At the estimate's time.
    """
    matrix, vector = _inverse_and_solve(est.cov, est.mean)
    return Information(est.t, vector, matrix)


def from_information(info: Information) -> Estimate:
    """Moment form (spec 06 §5.1): P = Y^-1, x = Y^-1 y, by Cholesky solves.

    Parameters
    ----------
    info : Information

    Returns
    -------
    Estimate
        At the information pair's time.
    """
    cov, mean = _inverse_and_solve(info.matrix, info.vector)
    return Estimate(info.t, mean, cov)


def kl_divergence(p: Estimate, q: Estimate) -> float:
    """Spec 06 (6.67): KL(p || q) = 1/2 [tr(Pq^-1 Pp) - n + |xq - xp|^2_{Pq^-1} + ln det Pq/det Pp].

    With Pp = Lp Lp^T and Pq = Lq Lq^T: tr(Pq^-1 Pp) = ||Lq^-1 Lp||_F^2, the Mahalanobis term is
    ||Lq^-1 (xq - xp)||^2 and ln det P = 2 sum ln diag L, so no inverse or determinant is formed.
    The ½ factors are included: the event statistic of spec 06 is this D itself.

    Parameters
    ----------
    p : Estimate
        The density the divergence is measured from (spec 06: the corrected density x^c, P^c).
    q : Estimate
        The reference density (spec 06: the replica x-bar, P-bar).

    Returns
    -------
    float
        D >= 0, zero iff the densities are equal.

    Raises
    ------
    ValueError
        If the dimensions differ or the times differ by more than 1e-9 relative.
    """
    if p.dim != q.dim:
        raise ValueError(f"kl divergence of densities of dimension {p.dim} and {q.dim}")
    if abs(p.t - q.t) > 1e-9 * max(1.0, abs(p.t)):
        raise ValueError(f"kl divergence of densities at t={p.t:.12g} and t={q.t:.12g}")
    lp, lq = np.linalg.cholesky(p.cov), np.linalg.cholesky(q.cov)
    a = np.linalg.solve(lq, lp)
    b = np.linalg.solve(lq, q.mean - p.mean)
    log_det_ratio = 2.0 * float(np.sum(np.log(np.diag(lq))) - np.sum(np.log(np.diag(lp))))
    return 0.5 * (float(np.sum(a * a)) - p.dim + float(b @ b) + log_det_ratio)
