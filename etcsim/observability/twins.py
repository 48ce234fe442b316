"""Multi-start twin search (spec 04 §8.4): states whose noise-free ranges equal the given ones.

A test oracle for the gap between the Gramian condition and observability (spec 04 §4.5): it
returns the distinct solutions it finds, and is not guaranteed complete. Starts come from
``numpy.random.default_rng(seed)``, never from global random state.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import least_squares

from etcsim.observability.gramian import quadrature_weights
from etcsim.observability.regressors import equivalent_target, model_degree

__all__ = ["find_twins", "model_ranges"]

_ACCEPT = 1e-20  # §8.4: accept a solution with J < 1e-20
_CLUSTER = 1e-6  # §8.4: relative clustering tolerance


def _powers(delta: np.ndarray, degree: int) -> np.ndarray:
    """delta^j / j! for j = 0..k, shape (N, k + 1): q(t) = powers @ (q0, v0, a) blocks."""
    return np.stack([delta**j / math.factorial(j) for j in range(degree + 1)], axis=1)


def model_ranges(
    model: str,
    t: np.ndarray,
    path: np.ndarray,
    x0: np.ndarray,
    *,
    t0: float | None = None,
    v_known: np.ndarray | None = None,
) -> np.ndarray:
    """Spec 04 (4.5), (4.64): noise-free ranges r(t) = ||p_e(t) - q(t; x0)|| of a state.

    Parameters
    ----------
    model : str
        Any key of `MODEL_DEGREE`.
    t : array_like, shape (N,)
        Sample times, s.
    path : array_like, shape (N, n)
        Tracker positions (lambda for navigation), m.
    x0 : array_like, shape ((k + 1) n,)
        State of `model` at t0: q0, (q0, v), (q0, v0, a), (rho0, v_c) or rho0.
    t0 : float, optional
        Time origin of delta; t[0] by default.
    v_known : array_like, shape (n,), optional
        Known velocity of K, or known current of ``nav_known_current``, m/s.

    Returns
    -------
    ndarray, shape (N,)
    """
    t = np.asarray(t, dtype=float)
    degree = model_degree(model)
    t0 = t[0] if t0 is None else t0
    p_e = equivalent_target(model, t, path, t0=t0, v_known=v_known)[1]
    x0 = np.asarray(x0, dtype=float)
    if x0.shape != ((degree + 1) * p_e.shape[1],):
        raise ValueError(f"`x0` must have shape ({(degree + 1) * p_e.shape[1]},), found {x0.shape}")
    return np.linalg.norm(p_e - _powers(t - t0, degree) @ x0.reshape(degree + 1, -1), axis=1)


def find_twins(
    model: str,
    t: np.ndarray,
    paths: list[np.ndarray],
    ranges: list[np.ndarray],
    *,
    t0: float | None = None,
    v_known: np.ndarray | None = None,
    n_starts: int = 200,
    seed: int = 0,
) -> list[np.ndarray]:
    """Spec 04 §8.4: minimise J(x') = sum w (||p - q(t; x')||^2 - r^2)^2 / sum w r^4 from starts.

    Each start runs ``scipy.optimize.least_squares`` (xtol = ftol = gtol = 1e-14, analytic
    Jacobian). Starting positions are drawn from N(centroid, (2 max r)^2) around the tracker
    centroid, velocities and accelerations from N(0, 1) scaled by the path extent over the
    window length (to the first and second power). Solutions with J < 1e-20 are kept and
    clustered with relative tolerance 1e-6.

    Parameters
    ----------
    model : str
        Any key of `MODEL_DEGREE`; the state searched is that of `model` (for navigation
        (rho0, v_c), with rho relative to the beacon).
    t : array_like, shape (N,)
        Common sample times, s.
    paths : list of array_like, shape (N, n)
        Tracker positions (lambda for navigation), m.
    ranges : list of array_like, shape (N,)
        Noise-free ranges of each path, m.
    t0 : float, optional
        Time origin of delta; t[0] by default.
    v_known : array_like, shape (n,), optional
        Known velocity of K, or known current of ``nav_known_current``, m/s.
    n_starts : int
        Number of random starts, >= 1.
    seed : int
        Seed of the start generator.

    Returns
    -------
    list of ndarray, shape ((k + 1) n,)
        Distinct solutions, most often found first.
    """
    if n_starts < 1:
        raise ValueError(f"`n_starts` must be >= 1, found {n_starts}")
    if len(ranges) != len(paths):
        raise ValueError(f"{len(paths)} `paths` but {len(ranges)} `ranges`")
    t = np.asarray(t, dtype=float)
    degree = model_degree(model)
    t0 = t[0] if t0 is None else t0
    p_e = np.stack([equivalent_target(model, t, p, t0=t0, v_known=v_known)[1] for p in paths])
    r2 = np.square(np.asarray(ranges, dtype=float))
    if r2.shape != p_e.shape[:2]:
        raise ValueError(f"every range must have shape ({t.size},), found {r2.shape[1:]}")
    dim = p_e.shape[2]
    omega = quadrature_weights(t)
    scale = np.sqrt(omega / np.sum(omega * r2**2))  # the squared residuals sum to J
    powers = _powers(t - t0, degree)

    def residual(x: np.ndarray) -> np.ndarray:
        diff = p_e - powers @ x.reshape(degree + 1, dim)
        return (scale * (np.einsum("ijk,ijk->ij", diff, diff) - r2)).ravel()

    def jacobian(x: np.ndarray) -> np.ndarray:
        diff = p_e - powers @ x.reshape(degree + 1, dim)
        # d/dx_j of ||p - sum_j powers_j x_j||^2 is -2 powers_j (p - q)
        jac = -2.0 * scale[None, :, None, None] * powers[None, :, :, None] * diff[:, :, None, :]
        return jac.reshape(-1, (degree + 1) * dim)

    rng = np.random.default_rng(seed)
    centroid = p_e.reshape(-1, dim).mean(axis=0)
    extent = float(np.max(np.ptp(p_e.reshape(-1, dim), axis=0)))
    span = t[-1] - t[0]
    spreads = [2.0 * math.sqrt(r2.max())] + [extent / span**j for j in range(1, degree + 1)]
    found: list[tuple[np.ndarray, int]] = []
    for _ in range(n_starts):
        start = np.concatenate(
            [rng.normal(centroid if j == 0 else 0.0, s, dim) for j, s in enumerate(spreads)]
        )
        sol = least_squares(residual, start, jac=jacobian, xtol=1e-14, ftol=1e-14, gtol=1e-14)
        if 2.0 * sol.cost >= _ACCEPT:
            continue
        for k, (x, count) in enumerate(found):
            if np.linalg.norm(sol.x - x) <= _CLUSTER * max(np.linalg.norm(x), 1.0):
                found[k] = (x, count + 1)
                break
        else:
            found.append((sol.x, 1))
    return [x for x, _ in sorted(found, key=lambda item: -item[1])]
