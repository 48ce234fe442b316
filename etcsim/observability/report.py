"""`observability_report` (spec 04 §8.5-§8.6) and the batch least-squares localizer (§7.4).

The report samples the tracker paths, runs the normalised Gramian test (§8.2) and the
moving-mirror test (§8.3), and classifies by the verdict table of §8.5:

==========================================  ==========================================
condition                                   verdict
==========================================  ==========================================
full rank                                   ``observable``
rank-deficient, ``mode="difference"``       ``unobservable_from_difference``
rank-deficient, A, K or nav-known           ``unobservable`` (the test is iff)
rank-deficient, B, C or NAV, mirror found   ``unobservable`` (explicit twin)
rank-deficient, no mirror                   ``inconclusive``; ``unobservable`` when
                                            ``twin_search`` finds a twin
==========================================  ==========================================

A twin found by the search proves unobservability (Def. 4.1: one pair of states with equal
outputs suffices), so it turns ``inconclusive`` into ``unobservable``.

Theorem ids (``ObservabilityReport.theorem``): the theorem whose condition was tested,

==========================  =========================  ==========================
model                       single / stacked           difference
==========================  =========================  ==========================
``fixed``                   ``"Thm 4.1"``              ``"Thm 4.6"``
``known_velocity``          ``"Thm 4.1 (§4.2)"``       ``"Thm 4.6 (§4.2)"``
``const_velocity``          ``"Thm 4.2"``              ``"Thm 4.7"``
``const_accel``             ``"Thm 4.4"``              ``"Thm 4.8"``
``nav_current``             ``"Thm 4.9"``              --
``nav_known_current``       ``"Thm 4.9 (§6.3)"``       --
==========================  =========================  ==========================

except that an unobservable verdict of const_velocity, const_accel or nav_current rests on the
twin, ``"mirror (§4.5)"`` (targets), ``"mirror (§6.3)"`` (navigation) or ``"twin search (§8.4)"``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from etcsim.observability.gramian import (
    Mode,
    column_normalize,
    gramian,
    normalized_gramian_svd,
    quadrature_weights,
)
from etcsim.observability.mirror import mirror_test
from etcsim.observability.regressors import (
    equivalent_target,
    integrate_velocity,
    model_degree,
    regressor,
    regressor_difference,
)
from etcsim.observability.twins import find_twins, model_ranges

__all__ = ["ObservabilityReport", "batch_localize", "observability_report"]

_THEOREM: dict[str, tuple[str, str | None]] = {
    "fixed": ("Thm 4.1", "Thm 4.6"),
    "known_velocity": ("Thm 4.1 (§4.2)", "Thm 4.6 (§4.2)"),
    "const_velocity": ("Thm 4.2", "Thm 4.7"),
    "const_accel": ("Thm 4.4", "Thm 4.8"),
    "nav_current": ("Thm 4.9", None),
    "nav_known_current": ("Thm 4.9 (§6.3)", None),
}
_IFF_MODELS = ("fixed", "known_velocity", "nav_known_current")
_TWIN_TOL = 1e-6  # relative distance below which a searched solution is the truth itself

PathLike = np.ndarray | Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True, slots=True, eq=False)
class ObservabilityReport:
    """Spec 04 §8.5-§8.6: the Gramian spectrum, mirror test and verdict for one scene.

    Parameters
    ----------
    model : str
        Target or navigation model (`MODEL_DEGREE`).
    mode : {"single", "stacked", "difference"}
        How the trackers' ranges were combined.
    dim : int
        Spatial dimension n.
    n_trackers : int
        Number of tracker paths (1 for navigation).
    n_cols : int
        Regressor columns m.
    rank : int
        Numerical rank of the normalised Gramian.
    singular_values : ndarray, shape (m,)
        Of the column-normalised sampled regressor.
    lam_min : float
        lambda_min of the normalised Gramian.
    cond : float
        Its condition number (inf when singular).
    logdet : float
        Its log determinant (-inf when singular).
    W_raw : ndarray, shape (m, m)
        The raw Gramian int F^T F dt in SI units.
    weak : bool
        Full rank with lam_min below the weak threshold.
    mirror_mu : float
        mu of the moving-mirror test (a mirror iff mu < mirror_tol).
    mirror_e : ndarray, shape (n,)
        Its direction e.
    twin : callable or None
        ``twin(x0)``: a state with the same noise-free data as x0 (the mirror twin, or a
        twin-search solution, None where the search finds none); None when no twin is known.
    verdict : str
        ``observable``, ``unobservable``, ``unobservable_from_difference`` or ``inconclusive``.
    theorem : str
        Theorem id of the verdict (module docstring).
    """

    model: str
    mode: str
    dim: int
    n_trackers: int
    n_cols: int
    rank: int
    singular_values: np.ndarray
    lam_min: float
    cond: float
    logdet: float
    W_raw: np.ndarray
    weak: bool
    mirror_mu: float
    mirror_e: np.ndarray
    twin: Callable[[np.ndarray], np.ndarray | None] | None
    verdict: str
    theorem: str

    def to_dict(self) -> dict[str, Any]:
        """JSON-able fields: ``cols`` is `n_cols`, non-finite floats become None, arrays lists,
        and ``twin`` becomes the flag ``has_twin``."""

        def number(x: float) -> float | None:
            return float(x) if math.isfinite(x) else None

        return {
            "model": self.model,
            "mode": self.mode,
            "dim": self.dim,
            "n_trackers": self.n_trackers,
            "rank": self.rank,
            "cols": self.n_cols,
            "singular_values": self.singular_values.tolist(),
            "lam_min": number(self.lam_min),
            "cond": number(self.cond),
            "logdet": number(self.logdet),
            "W_raw": self.W_raw.tolist(),
            "weak": self.weak,
            "mirror_mu": number(self.mirror_mu),
            "mirror_e": self.mirror_e.tolist(),
            "has_twin": self.twin is not None,
            "verdict": self.verdict,
            "theorem": self.theorem,
        }

    def summary(self) -> str:
        """A few lines for people: rank, lambda_min, condition, verdict, theorem, mirror test."""
        weak = " (weak)" if self.weak else ""
        twin = "a twin is available" if self.twin is not None else "no twin known"
        direction = ", ".join(f"{x:+.4f}" for x in self.mirror_e)
        return "\n".join(
            [
                f"model {self.model}, {self.mode} mode, {self.dim}-D, {self.n_trackers} tracker(s)",
                f"rank {self.rank}/{self.n_cols}",
                f"lambda_min {self.lam_min:.3e}{weak}",
                f"condition {self.cond:.3e}",
                f"verdict {self.verdict} ({self.theorem})",
                f"mirror test mu = {self.mirror_mu:.3e}, e = ({direction}); {twin}",
            ]
        )


def observability_report(
    t: np.ndarray | None,
    tracker_traj: PathLike | list[PathLike] | None,
    target_model: str,
    *,
    mode: Mode | None = None,
    v_known: np.ndarray | None = None,
    u: PathLike | None = None,
    window: tuple[float, float] | None = None,
    rank_tol: float = 1e-10,
    mirror_tol: float = 1e-10,
    weak_tol: float = 1e-6,
    twin_search: bool = False,
    x_true: np.ndarray | None = None,
    samples: int = 2001,
) -> ObservabilityReport:
    """Spec 04 §8.5-§8.6: is the state determined by the ranges along these tracker paths?

    Paths are sampled at `t`, restricted to `window` when both are given, or at `samples`
    uniform instants of `window` when `t` is None; the time origin t0 is the first sample.
    A path is an array of samples, shape (N, n), at the given `t`; a `Trajectory`
    (``position(t)``); or a callable ``p(t)`` returning shape (N, n). A list or tuple holds
    several trackers.

    Navigation models take no `tracker_traj`, but the water-relative velocity `u`: a
    `Trajectory` is integrated exactly, lambda(t) = u.position(t) - u.position(t0) (its
    velocity is u, e.g. `EXAMPLE2_LAMBDA`); samples of shape (N, n) or a callable ``u(t)`` are
    velocities, integrated by the trapezoid rule with lambda(t0) = 0 (`integrate_velocity`).

    Parameters
    ----------
    t : array_like, shape (N,), or None
        Sample times, s; None to sample `window` uniformly (callables and trajectories only).
    tracker_traj : path or list of paths, or None
        Tracker path(s), m; None for the navigation models.
    target_model : str
        Any key of `MODEL_DEGREE`.
    mode : {"single", "stacked", "difference"}, optional
        Default ``single`` for one tracker, ``stacked`` for several (§5).
    v_known : array_like, shape (n,), optional
        Known target velocity (``known_velocity``) or current (``nav_known_current``), m/s.
    u : path, optional
        Water-relative velocity for the navigation models (see above).
    window : (float, float), optional
        Observation window (t0, tf), s.
    rank_tol : float
        Relative singular-value threshold of the rank (§8.2).
    mirror_tol : float
        Threshold on the mirror test's mu (§8.3).
    weak_tol : float
        lambda_min threshold of the weak flag (§8.2).
    twin_search : bool
        On an ``inconclusive`` verdict, search for a twin of `x_true` (§8.4); one found makes
        the verdict ``unobservable``.
    x_true : array_like, shape ((k + 1) n,), optional
        The state whose twin the search looks for; required with `twin_search`.
    samples : int
        Number of uniform samples of `window` when `t` is None.

    Returns
    -------
    ObservabilityReport
    """
    degree = model_degree(target_model)
    navigation = target_model.startswith("nav_")
    if twin_search and x_true is None:
        raise ValueError("`twin_search` needs `x_true`, the state whose twin it looks for")
    times, keep = _sample_times(t, window, samples)
    paths = _paths(target_model, tracker_traj, u, times, keep)
    if len({p.shape[1] for p in paths}) != 1:
        raise ValueError(f"`tracker_traj` paths differ in dimension: {[p.shape[1] for p in paths]}")
    mode = mode or ("single" if len(paths) == 1 else "stacked")
    svd = normalized_gramian_svd(
        target_model,
        times,
        paths,
        mode=mode,
        v_known=v_known,
        rank_tol=rank_tol,
        weak_tol=weak_tol,
    )
    target, p_e = _equivalent(target_model, times, paths, v_known)
    if mode == "difference":
        w_raw = gramian(times, regressor_difference(target, times, p_e[0], p_e[1]))
    else:
        w_raw = sum(gramian(times, regressor(target, times, p)) for p in p_e)
    # Navigation's mirror acts on lambda (§6.3), the negated equivalent path.
    mirror_paths = [-p for p in p_e] if navigation else p_e
    mirror = mirror_test(times, mirror_paths, degree, navigation=navigation, mirror_tol=mirror_tol)

    verdict, theorem, twin = _verdict(target_model, mode, svd.rank == svd.n_cols, mirror.twin_fn)
    if verdict == "inconclusive" and twin_search:
        searched = _searched_twin(target_model, times, paths, v_known)
        if searched(x_true) is not None:
            verdict, theorem, twin = "unobservable", "twin search (§8.4)", searched
    return ObservabilityReport(
        model=target_model,
        mode=mode,
        dim=paths[0].shape[1],
        n_trackers=len(paths),
        n_cols=svd.n_cols,
        rank=svd.rank,
        singular_values=svd.singular_values,
        lam_min=svd.lam_min,
        cond=svd.cond,
        logdet=svd.logdet,
        W_raw=w_raw,
        weak=svd.weak,
        mirror_mu=mirror.mu,
        mirror_e=mirror.e,
        twin=twin,
        verdict=verdict,
        theorem=theorem,
    )


def _paths(
    model: str,
    tracker_traj: PathLike | list[PathLike] | None,
    u: PathLike | None,
    times: np.ndarray,
    keep: np.ndarray | None,
) -> list[np.ndarray]:
    """The sampled tracker paths, or the single lambda of a navigation model."""
    if model.startswith("nav_"):
        if tracker_traj is not None:
            raise ValueError(f"`tracker_traj` must be None for {model!r}; pass `u`")
        if u is None:
            raise ValueError(f"`u` is required for navigation model {model!r}")
        return [_displacement(u, times, keep)]
    if u is not None:
        raise ValueError(f"`u` is for the navigation models only, not {model!r}")
    if tracker_traj is None:
        raise ValueError(f"`tracker_traj` is required for target model {model!r}")
    many = isinstance(tracker_traj, list | tuple)
    return [
        _sample(p, times, keep, "tracker_traj") for p in (tracker_traj if many else [tracker_traj])
    ]


def _verdict(
    model: str, mode: str, full_rank: bool, mirror_twin: Callable | None
) -> tuple[str, str, Callable | None]:
    """The §8.5 table: (verdict, theorem id, twin) before any twin search."""
    single_id, difference_id = _THEOREM[model]
    theorem = difference_id if mode == "difference" else single_id
    if full_rank:
        return "observable", theorem, None
    if mode == "difference":
        return "unobservable_from_difference", theorem, mirror_twin
    if model in _IFF_MODELS:
        return "unobservable", theorem, mirror_twin
    if mirror_twin is not None:
        mirror_id = "mirror (§6.3)" if model.startswith("nav_") else "mirror (§4.5)"
        return "unobservable", mirror_id, mirror_twin
    return "inconclusive", theorem, None


def _sample_times(
    t: np.ndarray | None, window: tuple[float, float] | None, samples: int
) -> tuple[np.ndarray, np.ndarray | None]:
    """The sample times and, for given `t`, the mask of those inside `window` (None if made)."""
    if window is not None:
        t0, tf = (float(x) for x in window)
        if not tf > t0:
            raise ValueError(f"`window` must have tf > t0, found {window}")
    if t is None:
        if window is None:
            raise ValueError("`window` is required when `t` is None")
        if samples < 2:
            raise ValueError(f"`samples` must be >= 2, found {samples}")
        return np.linspace(t0, tf, samples), None
    t = np.asarray(t, dtype=float)
    if t.ndim != 1:
        raise ValueError(f"`t` must be 1-D, found shape {t.shape}")
    keep = np.ones(t.size, bool) if window is None else (t >= t0) & (t <= tf)
    if np.count_nonzero(keep) < 2:
        raise ValueError(f"fewer than 2 samples of `t` lie in `window` {window}")
    return t[keep], keep


def _sample(path: PathLike, times: np.ndarray, keep: np.ndarray | None, name: str) -> np.ndarray:
    """A path at the sample times: a trajectory's position, a callable's value, masked samples."""
    if hasattr(path, "position"):
        values = path.position(times)
    elif callable(path):
        values = path(times)
    else:
        if keep is None:
            raise ValueError(f"sampled `{name}` needs the sample times `t`")
        values = np.asarray(path, dtype=float)
        if values.ndim != 2 or values.shape[0] != keep.size:
            raise ValueError(f"`{name}` must have shape ({keep.size}, n), found {values.shape}")
        values = values[keep]
    values = np.asarray(values, dtype=float)
    if values.shape[:1] != times.shape or values.ndim != 2:
        raise ValueError(f"`{name}` must give shape ({times.size}, n), found {values.shape}")
    return values


def _displacement(u: PathLike, times: np.ndarray, keep: np.ndarray | None) -> np.ndarray:
    """lambda on the samples: exact from a trajectory, by the trapezoid rule from velocities."""
    if hasattr(u, "position"):
        return _sample(u, times, keep, "u") - np.asarray(u.position(times[0]), dtype=float)
    return integrate_velocity(times, _sample(u, times, keep, "u"))


def _equivalent(
    model: str, t: np.ndarray, paths: list[np.ndarray], v_known: np.ndarray | None
) -> tuple[str, list[np.ndarray]]:
    """The equivalent target model and paths of `equivalent_target`, for every tracker."""
    pairs = [equivalent_target(model, t, p, v_known=v_known) for p in paths]
    return pairs[0][0], [p for _, p in pairs]


def _searched_twin(
    model: str, t: np.ndarray, paths: list[np.ndarray], v_known: np.ndarray | None
) -> Callable[[np.ndarray], np.ndarray | None]:
    """twin(x0): a twin-search solution (§8.4) other than x0 itself, or None."""

    def twin(x0: np.ndarray) -> np.ndarray | None:
        x0 = np.asarray(x0, dtype=float)
        ranges = [model_ranges(model, t, p, x0, v_known=v_known) for p in paths]
        for x in find_twins(model, t, paths, ranges, v_known=v_known):
            if np.linalg.norm(x - x0) > _TWIN_TOL * max(np.linalg.norm(x0), 1.0):
                return x
        return None

    return twin


def batch_localize(
    model: str,
    t: np.ndarray,
    p_meas: np.ndarray | list[np.ndarray],
    r_meas: np.ndarray | list[np.ndarray],
    *,
    t0: float | None = None,
    v_known: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    """Spec 04 §7.4, (4.12): w_hat = argmin sum_j omega_j (y_j - F(t_j) w)^2, x0 from its tail.

    y = r^2 - ||p_e||^2 (S1) and F are built from the measured paths (`equivalent_target`), the
    rows weighted by the square roots of the normalised trapezoid weights and stacked over
    trackers, and the least-squares problem solved by ``lstsq`` on the column-normalised matrix
    (not by inverting W). x0 is the linear block of w_hat: the state of `model`. A constant bias
    of y (E[n_r^2] = sigma_r^2) only moves the first entry of w_hat.

    Parameters
    ----------
    model : str
        Any key of `MODEL_DEGREE`.
    t : array_like, shape (N,)
        Sample times, s.
    p_meas : array_like, shape (N, n), or list of them
        Measured tracker positions (lambda for navigation), m.
    r_meas : array_like, shape (N,), or list of them
        Measured ranges of each tracker, m.
    t0 : float, optional
        Time origin of delta (x0 is the state at t0); t[0] by default.
    v_known : array_like, shape (n,), optional
        Known velocity of K, or known current of ``nav_known_current``, m/s.

    Returns
    -------
    x0_hat : ndarray, shape ((k + 1) n,)
    w_hat : ndarray, shape (m,)
    info : dict
        ``rank`` and ``cond`` of the column-normalised matrix, ``n_cols`` m, and
        ``residual_rms``, the weighted rms residual of y, m^2.
    """
    paths = list(p_meas) if isinstance(p_meas, list | tuple) else [p_meas]
    ranges = list(r_meas) if isinstance(r_meas, list | tuple) else [r_meas]
    if len(paths) != len(ranges):
        raise ValueError(f"{len(paths)} paths in `p_meas` but {len(ranges)} in `r_meas`")
    t = np.asarray(t, dtype=float)
    degree = model_degree(model)
    t0 = t[0] if t0 is None else t0
    omega = quadrature_weights(t)
    sqrt_w = np.sqrt(omega / (omega.sum() * len(paths)))
    rows, signal = [], []
    for path, r in zip(paths, ranges, strict=True):
        target, p_e = equivalent_target(model, t, path, t0=t0, v_known=v_known)
        r = np.asarray(r, dtype=float)
        if r.shape != t.shape:
            raise ValueError(f"`r_meas` must have shape {t.shape}, found {r.shape}")
        rows.append(sqrt_w[:, None] * regressor(target, t, p_e, t0=t0))
        # (S1), as etcsim.estimation.squared_range_signal (not imported: it loads casadi)
        signal.append(sqrt_w * (r**2 - np.einsum("ij,ij->i", p_e, p_e)))
    M_hat, norms = column_normalize(np.vstack(rows))
    y = np.concatenate(signal)
    solution, _, rank, sigma = np.linalg.lstsq(M_hat, y, rcond=None)
    w_hat = np.divide(solution, norms, out=np.zeros_like(solution), where=norms > 0.0)
    n_state = (degree + 1) * p_e.shape[1]
    info = {
        "rank": int(rank),
        "n_cols": M_hat.shape[1],
        "cond": float(sigma[0] / sigma[-1]) if sigma[-1] > 0.0 else math.inf,
        "residual_rms": float(np.linalg.norm(y - M_hat @ solution)),
    }
    return w_hat[-n_state:], w_hat, info
