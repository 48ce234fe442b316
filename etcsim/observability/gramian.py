"""The Gramian W = int F^T F dt (spec 04 Lemma 4.1) and its normalised rank test (spec 04 §8.2).

`gramian` is the raw quadrature in SI units, the thesis's degree-of-observability measure.
`normalized_gramian_svd` is the primary test for every theorem: it rebuilds F from centred,
scaled paths, weights the rows by the square roots of the trapezoid weights (normalised to sum
1), normalises the columns to unit length and reads the rank, lambda_min, the condition number and
log det of the normalised Gramian from one SVD. The tolerances are spec 04 §11.14's assumptions.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Literal

import numpy as np

from etcsim.observability.regressors import (
    equivalent_target,
    model_degree,
    regressor,
    regressor_difference,
)

__all__ = [
    "GramianSVD",
    "column_normalize",
    "gramian",
    "normalized_gramian_svd",
    "quadrature_weights",
]

Mode = Literal["single", "stacked", "difference"]


def quadrature_weights(t: np.ndarray) -> np.ndarray:
    """Spec 04 §8.1: trapezoid weights of the samples, summing to t[-1] - t[0].

    Parameters
    ----------
    t : array_like, shape (N,)
        Strictly increasing sample times, s; N >= 2.

    Returns
    -------
    ndarray, shape (N,)
    """
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise ValueError(f"`t` must be a 1-D array of at least 2 times, found shape {t.shape}")
    steps = np.diff(t)
    if np.any(steps <= 0.0):
        raise ValueError("`t` must be strictly increasing")
    w = np.zeros(t.size)
    w[:-1] += 0.5 * steps
    w[1:] += 0.5 * steps
    return w


def gramian(t: np.ndarray, F: np.ndarray, *, weights: str | np.ndarray = "trapezoid") -> np.ndarray:
    """Spec 04 Lemma 4.1, (4.12): W(t0, tf) = int F^T(t) F(t) dt, raw, in SI units.

    Parameters
    ----------
    t : array_like, shape (N,)
        Sample times, s.
    F : array_like, shape (N, m)
        Regressor rows at the sample times.
    weights : "trapezoid" or array_like, shape (N,)
        Quadrature weights, s: the trapezoid rule, or explicit weights.

    Returns
    -------
    ndarray, shape (m, m)
    """
    if isinstance(weights, str) and weights != "trapezoid":
        raise ValueError(f"`weights` must be 'trapezoid' or an array, found {weights!r}")
    F = np.asarray(F, dtype=float)
    omega = quadrature_weights(t) if isinstance(weights, str) else np.asarray(weights, float)
    if F.ndim != 2 or omega.shape != (F.shape[0],):
        raise ValueError(f"`F` of shape {F.shape} and `weights` of shape {omega.shape} disagree")
    return F.T @ (omega[:, None] * F)


def column_normalize(M: np.ndarray, *, zero_tol: float = 1e-10) -> tuple[np.ndarray, np.ndarray]:
    """Spec 04 §8.2 step 4: M_hat = M diag(1 / ||M_:,i||); a negligible column stays zero.

    A column whose norm is at most `zero_tol` times the largest (a coordinate that centring
    reduced to rounding noise) is set to zero rather than blown up to unit length: a zero
    column means immediate rank deficiency.

    Parameters
    ----------
    M : array_like, shape (N, m)
        Sampled, weighted regressor.
    zero_tol : float
        Relative column norm below which a column counts as zero.

    Returns
    -------
    M_hat : ndarray, shape (N, m)
    norms : ndarray, shape (m,)
        The column norms, 0 where the column counts as zero.
    """
    M = np.asarray(M, dtype=float)
    norms = np.linalg.norm(M, axis=0)
    norms = np.where(norms > zero_tol * norms.max(initial=0.0), norms, 0.0)
    scale = np.divide(1.0, norms, out=np.zeros_like(norms), where=norms > 0.0)
    return M * scale, norms


@dataclass(frozen=True, slots=True)
class GramianSVD:
    """Spec 04 §8.2 step 5-6: the spectrum of the normalised Gramian W_hat = M_hat^T M_hat.

    Parameters
    ----------
    singular_values : ndarray, shape (m,)
        sigma_1 >= ... >= sigma_m of M_hat.
    rank : int
        #{sigma_i > rank_tol sigma_1}.
    lam_min : float
        lambda_min(W_hat) = sigma_m^2.
    cond : float
        (sigma_1 / sigma_m)^2, inf when sigma_m = 0.
    logdet : float
        log det W_hat = 2 sum log sigma_i, -inf when sigma_m = 0.
    weak : bool
        Full rank with lam_min < weak_tol (weakly observable).
    """

    singular_values: np.ndarray
    rank: int
    lam_min: float
    cond: float
    logdet: float
    weak: bool

    @property
    def n_cols(self) -> int:
        """Column count m of the regressor."""
        return self.singular_values.size


def normalized_gramian_svd(
    model: str,
    t: np.ndarray,
    paths: list[np.ndarray],
    *,
    mode: Mode = "single",
    t0: float | None = None,
    v_known: np.ndarray | None = None,
    rank_tol: float = 1e-10,
    weak_tol: float = 1e-6,
) -> GramianSVD:
    """Spec 04 §8.2: centre, scale, sqrt-weight, column-normalise, SVD; rank, lambda_min, cond.

    1. Centre the equivalent paths (`equivalent_target`: p, p - delta v for K, lambda for
       navigation) by their trapezoid mean, pooled over trackers; not in difference mode.
    2. Scale time to tau = delta / (tf - t0) and lengths by L, the largest coordinate extent.
    3. Build M = diag(sqrt(omega)) F(tau, p~ / L), stacking the trackers' rows (``stacked``),
       or the difference rows of §5 (``difference``, two trackers).
    4.-6. Normalise the columns and read the spectrum (`GramianSVD`).

    Parameters
    ----------
    model : str
        Any key of `MODEL_DEGREE`; navigation models only in ``single`` mode.
    t : array_like, shape (N,)
        Common sample times of all paths, s.
    paths : list of array_like, shape (N, n)
        Tracker positions (lambda for navigation), m.
    mode : {"single", "stacked", "difference"}
        One path; any number of paths sharing w (§5); exactly two paths, difference signal.
    t0 : float, optional
        Time origin of delta; t[0] by default.
    v_known : array_like, shape (n,), optional
        Known velocity of K, or known current of ``nav_known_current``, m/s.
    rank_tol : float
        Relative singular-value threshold of the numerical rank.
    weak_tol : float
        lambda_min threshold of the weak flag.

    Returns
    -------
    GramianSVD

    Warns
    -----
    UserWarning
        When N < 10 m samples (the quadrature may misjudge the rank).
    """
    t = np.asarray(t, dtype=float)
    _check_mode(model, mode, len(paths))
    t0 = t[0] if t0 is None else t0
    omega = quadrature_weights(t)
    omega /= omega.sum()
    equivalent = [equivalent_target(model, t, p, t0=t0, v_known=v_known) for p in paths]
    target = equivalent[0][0]
    p_e = np.stack([p for _, p in equivalent])  # (n_trackers, N, n)
    extent = float(np.max(p_e.max(axis=1) - p_e.min(axis=1)))
    length = extent if extent > 0.0 else 1.0
    tau = (t - t0) / (t[-1] - t[0])
    sqrt_w = np.sqrt(omega)[:, None]
    if mode == "difference":
        M = sqrt_w * regressor_difference(target, tau, p_e[0] / length, p_e[1] / length, t0=0.0)
    else:
        mean = np.einsum("j,ijk->k", omega, p_e) / p_e.shape[0]
        centred = (p_e - mean) / length
        M = np.vstack([sqrt_w * regressor(target, tau, p, t0=0.0) for p in centred])
    if t.size < 10 * M.shape[1]:
        warnings.warn(
            f"{t.size} samples for {M.shape[1]} regressor columns (fewer than 10 per column): "
            "the quadrature may misjudge the rank",
            stacklevel=2,
        )
    return _spectrum(column_normalize(M, zero_tol=rank_tol)[0], rank_tol, weak_tol)


def _check_mode(model: str, mode: Mode, n_paths: int) -> None:
    model_degree(model)
    if mode not in ("single", "stacked", "difference"):
        raise ValueError(f"`mode` must be 'single', 'stacked' or 'difference', found {mode!r}")
    if n_paths == 0:
        raise ValueError("`paths` must hold at least one path")
    if mode == "single" and n_paths != 1:
        raise ValueError(f"`mode` 'single' takes one path, found {n_paths}")
    if mode == "difference" and n_paths != 2:
        raise ValueError(f"`mode` 'difference' takes two paths, found {n_paths}")
    if model.startswith("nav_") and mode != "single":
        raise ValueError(f"navigation model {model!r} takes `mode` 'single', found {mode!r}")


def _spectrum(M_hat: np.ndarray, rank_tol: float, weak_tol: float) -> GramianSVD:
    """Steps 5-6 of §8.2 on the column-normalised matrix."""
    m = M_hat.shape[1]
    sigma = np.zeros(m)
    values = np.linalg.svd(M_hat, compute_uv=False)
    sigma[: values.size] = values
    rank = int(np.count_nonzero(sigma > rank_tol * sigma[0])) if sigma[0] > 0.0 else 0
    lam_min = float(sigma[-1] ** 2)
    with np.errstate(divide="ignore"):
        cond = float((sigma[0] / sigma[-1]) ** 2) if sigma[-1] > 0.0 else np.inf
        logdet = float(2.0 * np.sum(np.log(sigma)))
    return GramianSVD(
        singular_values=sigma,
        rank=rank,
        lam_min=lam_min,
        cond=cond,
        logdet=logdet,
        weak=bool(rank == m and lam_min < weak_tol),
    )
