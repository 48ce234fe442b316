"""Regressors F(t), lifts w = f(x0) and LTV models of spec 04 §4-§6 (Methods 1 and 2).

Every case reduces to a polynomial target of degree k seen from one known path (spec 04 §0:
localization and navigation are dual), which `equivalent_target` makes explicit:

=========================  ===  ==================================  ==================
model                      k    equivalent path p_e(t)              state x0
=========================  ===  ==================================  ==================
``fixed`` (A)              0    p                                   q
``known_velocity`` (K)     0    p - delta v (§4.2)                  q0
``const_velocity`` (B)     1    p                                   (q0, v)
``const_accel`` (C)        2    p                                   (q0, v0, a)
``nav_current`` (NAV)      1    -lambda (§6.1)                      (rho0, v_c)
``nav_known_current``      0    -(lambda + delta v_c) (§6.3)        rho0
=========================  ===  ==================================  ==================

With y = r^2 - ||p_e||^2 (S1), the degree-k regressor is F = [scalar columns, -2 p_e^T,
-2 delta p_e^T, -delta^2 p_e^T] (vector block j carries -2 delta^j / j!) and the lift stacks the
coefficients of ||q(delta)||^2 above x0 (the §4.0 table, with the corrected factors of spec 04
§11.1). Time is absolute, in seconds; delta = t - t0 with t0 = t[0] unless given.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Literal

import numpy as np
from scipy.integrate import cumulative_trapezoid

__all__ = [
    "MODEL_DEGREE",
    "Model",
    "NavModel",
    "TargetModel",
    "equivalent_target",
    "integrate_velocity",
    "lift",
    "ltv_model",
    "model_degree",
    "regressor",
    "regressor_difference",
    "regressor_nav",
]

TargetModel = Literal["fixed", "known_velocity", "const_velocity", "const_accel"]
NavModel = Literal["nav_current", "nav_known_current"]
Model = TargetModel | NavModel

MODEL_DEGREE: dict[str, int] = {
    "fixed": 0,
    "known_velocity": 0,
    "const_velocity": 1,
    "const_accel": 2,
    "nav_current": 1,
    "nav_known_current": 0,
}
"""Polynomial degree k per model (spec 04 §2.1, §8.3): A, K, nav-known 0; B, NAV 1; C 2."""

# The equivalent target model of each degree: a fixed, constant-velocity or constant-accel target.
_TARGET_OF_DEGREE: dict[int, TargetModel] = {0: "fixed", 1: "const_velocity", 2: "const_accel"}

# Scalar columns (coefficient, power of delta) of the degree-k regressor, §4.0:
# [1], [1, 2 delta, delta^2], [1, 2 delta, delta^2, delta^3, delta^4 / 4].
_SCALAR_COLUMNS: dict[int, tuple[tuple[float, int], ...]] = {
    0: ((1.0, 0),),
    1: ((1.0, 0), (2.0, 1), (1.0, 2)),
    2: ((1.0, 0), (2.0, 1), (1.0, 2), (1.0, 3), (0.25, 4)),
}


def model_degree(model: str) -> int:
    """Polynomial degree k of `model` (spec 04 §8.3): the entry of `MODEL_DEGREE`.

    Parameters
    ----------
    model : str
        One of `MODEL_DEGREE`'s keys.

    Returns
    -------
    int
    """
    try:
        return MODEL_DEGREE[model]
    except KeyError:
        known = ", ".join(MODEL_DEGREE)
        raise ValueError(f"`model` must be one of {known}, found {model!r}") from None


def _times(t: np.ndarray) -> np.ndarray:
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size == 0:
        raise ValueError(f"`t` must be a non-empty 1-D array of times, found shape {t.shape}")
    return t


def _path(name: str, path: np.ndarray, n_samples: int) -> np.ndarray:
    path = np.asarray(path, dtype=float)
    if path.ndim != 2 or path.shape[0] != n_samples:
        raise ValueError(f"`{name}` must have shape ({n_samples}, n), found {path.shape}")
    return path


def _vector(name: str, value: np.ndarray | None, dim: int, model: str) -> np.ndarray:
    if value is None:
        raise ValueError(f"`{name}` is required for model {model!r}")
    value = np.asarray(value, dtype=float)
    if value.shape != (dim,):
        raise ValueError(f"`{name}` must have shape ({dim},), found {value.shape}")
    return value


def _elapsed(t: np.ndarray, t0: float | None) -> np.ndarray:
    """delta = t - t0 (4.20), t0 = t[0] by default."""
    return t - (t[0] if t0 is None else t0)


def equivalent_target(
    model: str,
    t: np.ndarray,
    path: np.ndarray,
    *,
    t0: float | None = None,
    v_known: np.ndarray | None = None,
) -> tuple[TargetModel, np.ndarray]:
    """Spec 04 §4.2, §6.1, §6.3: `model` as a fixed/CV/CA target seen from a known path p_e.

    The range satisfies r(t) = ||p_e(t) - q(t; x0)|| with q of the returned model and the
    state x0 of `model` (module table): K is case A in the target frame, p_e = p - delta v;
    navigation is a target at rho0 + delta v_c seen from p_e = -lambda, since
    rho = rho0 + lambda + delta v_c (4.64).

    Parameters
    ----------
    model : str
        Any key of `MODEL_DEGREE`.
    t : array_like, shape (N,)
        Sample times, s.
    path : array_like, shape (N, n)
        The tracker position p, or lambda (4.65) for the navigation models, m.
    t0 : float, optional
        Time origin of delta; t[0] by default.
    v_known : array_like, shape (n,), optional
        The known target velocity (``known_velocity``) or current v_c (``nav_known_current``),
        m/s; required by those two models and ignored by the others.

    Returns
    -------
    target_model : {"fixed", "const_velocity", "const_accel"}
    p_e : ndarray, shape (N, n)
    """
    degree = model_degree(model)
    t = _times(t)
    path = _path("path", path, t.size)
    if model in ("known_velocity", "nav_known_current"):
        shift = _elapsed(t, t0)[:, None] * _vector("v_known", v_known, path.shape[1], model)
        path = path - shift if model == "known_velocity" else path + shift
    if model.startswith("nav_"):
        path = -path
    return _TARGET_OF_DEGREE[degree], path


def regressor(
    model: TargetModel,
    t: np.ndarray,
    p: np.ndarray,
    *,
    t0: float | None = None,
    v_known: np.ndarray | None = None,
) -> np.ndarray:
    """Spec 04 §4.0, (4.10), (4.22), (4.42): the single-tracker rows F(t), y = r^2 - ||p||^2 = F w.

    A: [1, -2p^T]; K: [1, -2 p~^T] with p~ = p - delta v (and y = r^2 - ||p~||^2); B:
    [1, 2 delta, delta^2, -2p^T, -2 delta p^T]; C: [1, 2 delta, delta^2, delta^3, delta^4/4,
    -2p^T, -2 delta p^T, -delta^2 p^T].

    Parameters
    ----------
    model : {"fixed", "known_velocity", "const_velocity", "const_accel"}
        Target model (spec 04 §2.1).
    t : array_like, shape (N,)
        Sample times, s.
    p : array_like, shape (N, n)
        Tracker positions, m.
    t0 : float, optional
        Time origin of delta; t[0] by default.
    v_known : array_like, shape (n,), optional
        Known target velocity, m/s; required for ``known_velocity``.

    Returns
    -------
    ndarray, shape (N, m)
        m = 1 + n (A, K), 3 + 2n (B), 5 + 3n (C).
    """
    if model.startswith("nav_"):
        raise ValueError(f"`model` must be a target model, found {model!r}; use regressor_nav")
    target, p_e = equivalent_target(model, t, p, t0=t0, v_known=v_known)
    return _regressor(model_degree(target), _elapsed(_times(t), t0), p_e)


def _regressor(degree: int, delta: np.ndarray, p_e: np.ndarray) -> np.ndarray:
    """Degree-k rows [scalar columns, -2 delta^j / j! p_e^T for j = 0..k]."""
    scalars = [c * delta**power for c, power in _SCALAR_COLUMNS[degree]]
    blocks = [(-2.0 / math.factorial(j)) * delta[:, None] ** j * p_e for j in range(degree + 1)]
    return np.column_stack([*scalars, *blocks])


def regressor_nav(
    t: np.ndarray,
    lam: np.ndarray,
    *,
    t0: float | None = None,
    vc_known: np.ndarray | None = None,
) -> np.ndarray:
    """Spec 04 (4.67)-(4.69): F_N = [1, 2 delta, delta^2, 2 lambda^T, 2 delta lambda^T].

    With y = r^2 - ||lambda||^2 = F_N (||rho0||^2, rho0^T v_c, ||v_c||^2, rho0, v_c). With the
    current known (§6.3), F = [1, 2 lambda~^T] with lambda~ = lambda + delta v_c, y = r^2 -
    ||lambda~||^2 and w = (||rho0||^2, rho0). Both are the target rows of `regressor` seen from
    p_e = -lambda (resp. -lambda~), see `equivalent_target`.

    Parameters
    ----------
    t : array_like, shape (N,)
        Sample times, s.
    lam : array_like, shape (N, n)
        Integrated water-relative velocity lambda (4.65), lambda(t0) = 0, m.
    t0 : float, optional
        Time origin of delta; t[0] by default.
    vc_known : array_like, shape (n,), optional
        The known current v_c, m/s; given, the known-current rows are returned.

    Returns
    -------
    ndarray, shape (N, 3 + 2n), or (N, 1 + n) with `vc_known`
    """
    model = "nav_current" if vc_known is None else "nav_known_current"
    if vc_known is not None:
        vc_known = _vector("vc_known", vc_known, np.shape(lam)[-1], model)
    target, p_e = equivalent_target(model, t, lam, t0=t0, v_known=vc_known)
    return _regressor(model_degree(target), _elapsed(_times(t), t0), p_e)


def regressor_difference(
    model: TargetModel, t: np.ndarray, p1: np.ndarray, p2: np.ndarray, *, t0: float | None = None
) -> np.ndarray:
    """Spec 04 §5 (Thms 4.6-4.8, corrected factors): F = [2d^T, 2 delta d^T, delta^2 d^T].

    With d = p2 - p1 and y = r1^2 - r2^2 + ||p2||^2 - ||p1||^2 (4.51), y = F x0 for x0 = q
    (A), (q0, v) (B), (q0, v0, a) (C): vector block j carries 2 delta^j / j!. For K, whose
    relative baseline equals d, the rows are those of A and the signal is built from p - delta v.

    Parameters
    ----------
    model : {"fixed", "known_velocity", "const_velocity", "const_accel"}
        Target model.
    t : array_like, shape (N,)
        Sample times (simultaneous ranges of both trackers), s.
    p1, p2 : array_like, shape (N, n)
        Positions of trackers 1 and 2, m.
    t0 : float, optional
        Time origin of delta; t[0] by default.

    Returns
    -------
    ndarray, shape (N, (k + 1) n)
    """
    if model.startswith("nav_"):
        raise ValueError(f"`model` must be a target model, found {model!r}")
    degree = model_degree(model)
    t = _times(t)
    d = _path("p2", p2, t.size) - _path("p1", p1, t.size)
    delta = _elapsed(t, t0)
    return np.column_stack(
        [(2.0 / math.factorial(j)) * delta[:, None] ** j * d for j in range(degree + 1)]
    )


def lift(model: str, x0: np.ndarray) -> np.ndarray:
    """Spec 04 §4.0, (4.69), §6.3: the lifted parameters w = f(x0) of Method 1.

    A, K, nav-known: (||q0||^2, q0). B, NAV: (||q0||^2, q0^T v, ||v||^2, q0, v). C:
    (||q0||^2, q0^T v0, q0^T a + ||v0||^2, v0^T a, ||a||^2, q0, v0, a). For navigation q0, v
    read rho0, v_c.

    Parameters
    ----------
    model : str
        Any key of `MODEL_DEGREE`.
    x0 : array_like, shape ((k + 1) n,)
        Initial state: q0 (A, K), (q0, v) (B), (q0, v0, a) (C), (rho0, v_c) (NAV), rho0
        (nav-known).

    Returns
    -------
    ndarray, shape (m,)
    """
    degree = model_degree(model)
    x0 = np.asarray(x0, dtype=float)
    if x0.ndim != 1 or x0.size == 0 or x0.size % (degree + 1):
        raise ValueError(
            f"`x0` must be a stack of {degree + 1} equal blocks for {model!r}, found shape "
            f"{x0.shape}"
        )
    blocks = np.split(x0, degree + 1)
    q = blocks[0]
    if degree == 0:
        scalars = [q @ q]
    elif degree == 1:
        v = blocks[1]
        scalars = [q @ q, q @ v, v @ v]
    else:
        v, a = blocks[1:]
        scalars = [q @ q, q @ v, q @ a + v @ v, v @ a, a @ a]
    return np.concatenate([scalars, x0])


def _shift_matrix(degree: int, dim: int) -> np.ndarray:
    """Spec 04 (4.28), (4.46): A with identity blocks z_{q} <- z_{v} <- z_{a}, zero elsewhere."""
    n_scalar = len(_SCALAR_COLUMNS[degree])
    size = n_scalar + (degree + 1) * dim
    a = np.zeros((size, size))
    for j in range(degree):
        rows = slice(n_scalar + j * dim, n_scalar + (j + 1) * dim)
        cols = slice(n_scalar + (j + 1) * dim, n_scalar + (j + 2) * dim)
        a[rows, cols] = np.eye(dim)
    return a


def ltv_model(
    model: str, n: int, *, v_known: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray | None, Callable[..., np.ndarray]]:
    """Spec 04 Method 2, (4.27)-(4.30), (4.45)-(4.47), (4.73)-(4.77): dz/dt = A z + B u, y = C z.

    z stacks the scalar entries of the lift above the current state blocks (q(t), v(t), a),
    A shifts each block into the one above (nilpotent), and C(t) is F(t) with every block but
    the first zeroed, so that C(t) e^{A delta} = F(t) (4.32), (4.79).

    * Targets: B is None and y = r^2 - ||p||^2 (K: r^2 - ||p - delta v||^2).
    * ``nav_current``: z = (||rho0||^2, rho0^T v_c, ||v_c||^2, rho(t), v_c), B = [0; I; 0]
      with input u, and y = r^2 + ||lambda||^2 (note the sign, §6.2).
    * ``nav_known_current`` (DERIVED): z = (||rho0||^2, rho(t)), A = 0, B = [0; I] with input
      u + v_c, y = r^2 + ||lambda~||^2, C = [1, 2 lambda~^T], lambda~ = lambda + delta v_c.

    Parameters
    ----------
    model : str
        Any key of `MODEL_DEGREE`.
    n : int
        Spatial dimension.
    v_known : array_like, shape (n,), optional
        Known target velocity (``known_velocity``) or current (``nav_known_current``), m/s.

    Returns
    -------
    A : ndarray, shape (m, m)
    B : ndarray, shape (m, n), or None
        Input matrix for the navigation models, None for targets.
    C_row_fn : callable
        ``C_row_fn(t, p_or_lambda, t0)`` gives C(t): times of shape (N,) and a path of shape
        (N, n) (tracker positions, or lambda for navigation) give shape (N, m); a scalar time and
        shape (n,) give shape (m,).
    """
    degree = model_degree(model)
    if n < 1:
        raise ValueError(f"spatial dimension `n` must be >= 1, found {n}")
    if model in ("known_velocity", "nav_known_current"):
        v_known = _vector("v_known", v_known, n, model)
    a = _shift_matrix(degree, n)
    b = None
    n_scalar = len(_SCALAR_COLUMNS[degree])
    if model.startswith("nav_"):
        b = np.zeros((a.shape[0], n))
        b[n_scalar : n_scalar + n] = np.eye(n)

    def c_row(t: float | np.ndarray, path: np.ndarray, t0: float) -> np.ndarray:
        scalar = np.ndim(t) == 0
        times = np.atleast_1d(np.asarray(t, dtype=float))
        path = np.atleast_2d(np.asarray(path, dtype=float))
        _, p_e = equivalent_target(model, times, path, t0=t0, v_known=v_known)
        row = _regressor(degree, _elapsed(times, t0), p_e)
        row[:, n_scalar + n :] = 0.0
        return row[0] if scalar else row

    return a, b, c_row


def integrate_velocity(t: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Spec 04 (4.65): lambda(t) = int_{t0}^t u, by the trapezoid rule, lambda(t0) = 0.

    Parameters
    ----------
    t : array_like, shape (N,)
        Sample times, increasing, s.
    u : array_like, shape (N, n)
        Water-relative velocity samples, m/s.

    Returns
    -------
    ndarray, shape (N, n)
        lambda at the sample times, m.
    """
    t = _times(t)
    if np.any(np.diff(t) <= 0.0):
        raise ValueError("`t` must be strictly increasing")
    return cumulative_trapezoid(_path("u", u, t.size), t, axis=0, initial=0.0)
