"""The moving-mirror test (spec 04 §4.5, §6.3, §8.3): a necessary condition with explicit twins.

If e^T p_i(t) = pi(delta) for one unit vector e, one polynomial pi of the model's degree k and
every tracker i, then reflecting the target across the moving hyperplane {x : e^T x = pi(delta)}
gives a different target of the same model with identical ranges: the system is unobservable.
For navigation the path is lambda, the polynomial has no constant term (lambda(t0) = 0), and the
reflection acts on rho (§6.3).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from etcsim.observability.gramian import quadrature_weights

__all__ = ["MirrorResult", "mirror_test"]

_HYPERPLANE_RATIO = 1e-12  # §8.3 step 2: below it the centred path spans fewer than n directions


@dataclass(frozen=True, slots=True)
class MirrorResult:
    """Outcome of `mirror_test` (spec 04 §8.3).

    Parameters
    ----------
    mu : float
        Fraction in [0, 1] of the motion along `e` that no degree-k polynomial explains.
    e : ndarray, shape (n,)
        Unit direction minimising mu.
    coeffs : ndarray, shape (k + 1,)
        c_0..c_k of the weighted least-squares fit e^T p(t) ~ sum_j c_j delta^j, physical
        delta in s (for navigation, of e^T lambda, with c_0 = 0 and beta = c_1).
    twin_fn : callable or None
        ``twin_fn(x0)`` maps a state of shape ((k + 1) n,) to its mirror twin, with identical
        ranges; None when no mirror exists (mu >= mirror_tol).
    """

    mu: float
    e: np.ndarray
    coeffs: np.ndarray
    twin_fn: Callable[[np.ndarray], np.ndarray] | None

    @property
    def found(self) -> bool:
        """A mirror exists: the system is unobservable."""
        return self.twin_fn is not None


def mirror_test(
    t: np.ndarray,
    paths: list[np.ndarray],
    degree: int,
    *,
    navigation: bool = False,
    t0: float | None = None,
    mirror_tol: float = 1e-10,
) -> MirrorResult:
    """Spec 04 §8.3: smallest fraction mu of motion along e unexplained by a degree-k polynomial.

    With sqrt-weights of the normalised trapezoid rule, P_c the weighted-centred stacked paths,
    V the weighted Vandermonde matrix in tau = delta / (tf - t0) and P_perp = (I - Pi_V) P:
    G = P_c^T P_c; if lambda_min(G) / lambda_max(G) < 1e-12 the paths lie in a hyperplane and
    mu is that ratio; otherwise mu is the smallest generalised eigenvalue of (P_perp^T P_perp,
    G) (k >= 1) or the ratio itself (k = 0). A mirror exists iff mu < mirror_tol; its twin is

    * targets (§4.5): x_j' = x_j - 2 e (e^T x_j - j! c_j) for the blocks x = (q0, v0, a),
      e.g. q0' = q0 - 2e(e^T q0 - c0), v' = v - 2e(e^T v - c1), a' = a - 2e(e^T a - 2 c2);
    * navigation (§6.3): rho0' = (I - 2ee^T) rho0, v_c' = (I - 2ee^T) v_c - 2 e beta.

    Parameters
    ----------
    t : array_like, shape (N,)
        Common sample times, s.
    paths : list of array_like, shape (N, n)
        Tracker paths (p, or p - delta v for K), or the single lambda for navigation
        (lambda + delta v_c with the current known), m.
    degree : int
        Polynomial degree k of the model (`MODEL_DEGREE`).
    navigation : bool
        Use the navigation twin of §6.3 (paths are lambda, lambda(t0) = 0).
    t0 : float, optional
        Time origin of delta; t[0] by default.
    mirror_tol : float
        Threshold on mu.

    Returns
    -------
    MirrorResult
    """
    t = np.asarray(t, dtype=float)
    if degree not in (0, 1, 2):
        raise ValueError(f"`degree` must be 0, 1 or 2, found {degree}")
    if not paths:
        raise ValueError("`paths` must hold at least one path")
    stacked = np.vstack([np.asarray(p, dtype=float) for p in paths])
    if stacked.ndim != 2 or stacked.shape[0] != len(paths) * t.size:
        raise ValueError(f"every path must have shape ({t.size}, n)")
    t0 = t[0] if t0 is None else t0
    span = t[-1] - t[0]
    omega = quadrature_weights(t)
    sqrt_w = np.tile(np.sqrt(omega / (omega.sum() * len(paths))), len(paths))[:, None]
    tau = np.tile((t - t0) / span, len(paths))
    vander = np.vander(tau, degree + 1, increasing=True)

    weighted = sqrt_w * stacked
    centred = weighted - sqrt_w * (sqrt_w.T @ weighted)
    gram = centred.T @ centred
    values, vectors = np.linalg.eigh(gram)
    ratio = values[0] / values[-1] if values[-1] > 0.0 else 0.0
    if ratio < _HYPERPLANE_RATIO or degree == 0:
        mu, e = max(float(ratio), 0.0), vectors[:, 0]
    else:
        basis = np.linalg.qr(sqrt_w * vander)[0]
        residual = weighted - basis @ (basis.T @ weighted)
        values, vectors = scipy.linalg.eigh(residual.T @ residual, gram)
        mu, e = float(np.clip(values[0], 0.0, 1.0)), vectors[:, 0] / np.linalg.norm(vectors[:, 0])

    # pi in tau, then in physical delta: c_j = c~_j / span^j; navigation has no constant term.
    first = 1 if navigation else 0
    coeffs = np.zeros(degree + 1)
    if degree >= first:
        fit = np.linalg.lstsq(sqrt_w * vander[:, first:], weighted @ e, rcond=None)[0]
        coeffs[first:] = fit / span ** np.arange(first, degree + 1)
    twin = _twin(e, coeffs, -1.0 if navigation else 1.0) if mu < mirror_tol else None
    return MirrorResult(mu=mu, e=e, coeffs=coeffs, twin_fn=twin)


def _twin(e: np.ndarray, coeffs: np.ndarray, sign: float) -> Callable[[np.ndarray], np.ndarray]:
    """x_j' = x_j - 2 e (e^T x_j - sign j! c_j), the reflection across the moving hyperplane."""
    degree = coeffs.size - 1
    offsets = sign * coeffs * np.array([math.factorial(j) for j in range(degree + 1)])

    def twin_fn(x0: np.ndarray) -> np.ndarray:
        x0 = np.asarray(x0, dtype=float)
        if x0.shape != ((degree + 1) * e.size,):
            raise ValueError(f"`x0` must have shape ({(degree + 1) * e.size},), found {x0.shape}")
        blocks = x0.reshape(degree + 1, e.size)
        return (blocks - 2.0 * np.outer(blocks @ e - offsets, e)).ravel()

    return twin_fn
