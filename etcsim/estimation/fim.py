"""Bayesian Fisher information of range measurements and its ideal geometries (spec 05 §3-§4).

Trackers at known depths measure the 3-D range to targets whose horizontal position (model A,
x = q) or position and velocity (model B, x = [q; q-dot]) is estimated. Each range adds the
rank-one information (Omega) = p p^T / (sigma^2 d^2) on q, with p the horizontal vector tracker
minus target and d the slant range (5.12); the recursions of §3.5-§3.6 accumulate it, Lemma 5.1
(§3.7) gives it in closed form without a prior, and Theorems 5.1-5.3 (§4.2) bound its
determinant.

Shapes
------
Geometries are arrays with the tracker axis and the instant axis before the plane axis:
``p_trk`` has shape (..., p, k, 2) (trackers i = 1..p at instants n = 1..k), ``q_tgt`` shape
(..., k, 2) and the depth offsets ``dz`` (tracker depth minus target depth) shape (..., p) or a
scalar. The leading axes broadcast, so a stack of q targets, ``q_tgt`` of shape (q, k, 2) with
``dz`` of shape (q, p), gives the q information blocks (q, n, n) of the block-diagonal joint FIM
(§3.5); `joint_log_det` sums their log-determinants. The dense 2q x 2q (4q x 4q) matrix is never
built.

Geometry predicates (T14)
-------------------------
`attains_bound_a` and `attains_bound_b` say, per target and per model, whether a geometry
attains the bound of §4.2 exactly, by the exact optimality conditions of §4.3 with the tolerance
``rtol = 1e-6`` relative to the unit scale of s and of the normalised sums:

* (E1) every range is taken at d = d_max where dz != 0: max_{i,n} |s_n - (1 - c)| <= rtol, with
  s_n = ||p_n||^2 / d_n^2 and c = (dz / d_max)^2 (5.42);
* model A, (E2-A): |sum_{i,n} (1 - c) e_n| / sum_{i,n} (1 - c) <= rtol, with the doubled-angle
  phasor e_n = exp(j 2 gamma_n);
* model B, (E2-B): the same with the weights (1 - c) tau_n^m, for each of m = 0, 1, 2.

The model-A criterion is the doubled-angle sum over the whole window, not the literal "2 pi / p
apart" of Prop. 5.3: trackers at 0, 60 and 120 degrees attain the bound too, and so does one
tracker circling in N = 6 steps over k = 12 instants (which fails E2-B, §4.4 item 1), and so
does a pair 60 degrees apart circling that way, while the same pair at rest fails both. A range
beyond d_max (Assumption 3) has s > 1 - c and fails E1.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from etcsim.estimation.motion import transition
from etcsim.estimation.ranges import slant_range

__all__ = [
    "GeometryResidual",
    "InformationBound",
    "attains_bound_a",
    "attains_bound_b",
    "bound_a",
    "bound_b",
    "depth_ratio",
    "direction_cosines",
    "fim_a",
    "fim_b",
    "fim_closed_a",
    "fim_closed_b",
    "fim_step_linear",
    "geometry_residual_a",
    "geometry_residual_b",
    "horizontal_radius",
    "joint_log_det",
    "measurement_lags",
    "omega",
]

GEOMETRY_RTOL = 1e-6
"""Tolerance of the geometry predicates (T14), relative to the unit scale of s and of (E2)."""


def _swap(a: np.ndarray) -> np.ndarray:
    return np.swapaxes(a, -1, -2)


def _check_positive(name: str, value) -> None:
    if not np.all(np.asarray(value) > 0.0):
        raise ValueError(f"`{name}` must be > 0, found {value}")


def _check_count(name: str, value: int, low: int) -> None:
    if int(value) != value or value < low:
        raise ValueError(f"`{name}` must be an integer >= {low}, found {value}")


def _square(name: str, a, n: int) -> np.ndarray:
    a = np.asarray(a, dtype=float)
    if a.shape[-2:] != (n, n):
        raise ValueError(f"`{name}` must have shape (..., {n}, {n}), found {a.shape}")
    return a


def _unit_vectors(p_trk, q_tgt, dz) -> tuple[np.ndarray, np.ndarray]:
    """Horizontal relative vectors p_trk - q_tgt, shape (..., p, k, 2), and their slant ranges."""
    p_trk = np.asarray(p_trk, dtype=float)
    q_tgt = np.asarray(q_tgt, dtype=float)
    if p_trk.ndim < 3 or p_trk.shape[-1] != 2:
        raise ValueError(f"`p_trk` must have shape (..., p, k, 2), found {p_trk.shape}")
    if q_tgt.ndim < 2 or q_tgt.shape[-1] != 2:
        raise ValueError(f"`q_tgt` must have shape (..., k, 2), found {q_tgt.shape}")
    if p_trk.shape[-2] != q_tgt.shape[-2]:
        raise ValueError(
            f"`p_trk` has {p_trk.shape[-2]} instants and `q_tgt` {q_tgt.shape[-2]}; they must agree"
        )
    rel = p_trk - q_tgt[..., None, :, :]
    d = slant_range(p_trk, q_tgt[..., None, :, :], np.asarray(dz, dtype=float)[..., None])
    if np.any(d == 0.0):
        raise ValueError("range information is undefined at zero range (tracker on the target)")
    return rel, d


def measurement_lags(k: int, ts: float) -> np.ndarray:
    """Spec 05 §3.7: the lags tau_n = (k - n) T_s of the measurements n = 1..k behind instant k.

    Parameters
    ----------
    k : int
        Number of measurements, >= 1.
    ts : float
        Sampling period T_s in seconds.

    Returns
    -------
    ndarray, shape (k,)
    """
    _check_count("k", k, 1)
    return (k - np.arange(1, k + 1)) * float(ts)


def depth_ratio(dz, d_max: float) -> np.ndarray:
    """Spec 05 (5.42): c = (dz / d_max)^2, the share of a range at d_max lost to the depth offset.

    Parameters
    ----------
    dz : float or array_like
        Depth offset(s) tracker minus target, in metres.
    d_max : float
        Largest measurable range (Assumption 3), in metres, > 0.

    Returns
    -------
    ndarray, shape of `dz`
    """
    _check_positive("d_max", d_max)
    return np.square(np.asarray(dz, dtype=float) / d_max)


def horizontal_radius(dz, d_max: float) -> np.ndarray:
    """Spec 05 §4.1: rho = sqrt(d_max^2 - dz^2), the horizontal distance at which d = d_max.

    Parameters
    ----------
    dz : float or array_like
        Depth offset(s) tracker minus target, |dz| <= d_max, in metres.
    d_max : float
        Largest measurable range, in metres, > 0.

    Returns
    -------
    ndarray, shape of `dz`
    """
    c = depth_ratio(dz, d_max)
    if np.any(c > 1.0):
        raise ValueError(f"depth offset `dz` must not exceed `d_max` = {d_max}, found {dz}")
    return d_max * np.sqrt(1.0 - c)


def direction_cosines(p_trk, q_tgt, dz) -> tuple[np.ndarray, np.ndarray]:
    """Spec 05 §3.7: a_n = (x_n - x_T,n) / d_n and b_n = (y_n - y_T,n) / d_n per tracker.

    Parameters
    ----------
    p_trk : array_like, shape (..., p, k, 2)
        Tracker horizontal positions at the instants n = 1..k, in metres.
    q_tgt : array_like, shape (..., k, 2)
        Target horizontal positions at the same instants.
    dz : float or array_like, shape (..., p)
        Depth offsets tracker minus target.

    Returns
    -------
    a, b : ndarray, shape (..., p, k)
        The stacked vectors a_{i alpha}, b_{i alpha}; a^2 + b^2 = s = 1 - dz^2 / d^2.
    """
    rel, d = _unit_vectors(p_trk, q_tgt, dz)
    return rel[..., 0] / d, rel[..., 1] / d


def omega(p_trk, q_tgt, dz, sigma) -> np.ndarray:
    """Spec 05 eq. (Omega), (5.30): Omega = p p^T / (sigma^2 d^2), the information of one range.

    Its trace is s / sigma^2 with s = 1 - dz^2 / d^2 <= 1 (§3.4).

    Parameters
    ----------
    p_trk : array_like, shape (..., 2)
        Tracker horizontal position(s), in metres.
    q_tgt : array_like, shape (..., 2)
        Target horizontal position(s).
    dz : float or array_like, shape (...)
        Depth offset(s) tracker minus target.
    sigma : float
        Standard deviation of the range noise, in metres, > 0.

    Returns
    -------
    ndarray, shape (..., 2, 2)
        Information on the target's horizontal position q.

    Raises
    ------
    ValueError
        At zero range, where the range gradient is undefined.
    """
    _check_positive("sigma", sigma)
    rel = np.asarray(p_trk, dtype=float) - np.asarray(q_tgt, dtype=float)
    if rel.shape[-1:] != (2,):
        raise ValueError(f"positions must be horizontal 2-vectors, found shape {rel.shape}")
    d = slant_range(p_trk, q_tgt, dz)
    if np.any(d == 0.0):
        raise ValueError("range information is undefined at zero range (tracker on the target)")
    u = rel / (sigma * d[..., None])
    return u[..., :, None] * u[..., None, :]


def fim_step_linear(info, a, omega_full, q=None) -> np.ndarray:
    """Spec 05 (5.26) I+ = (Q + A I^-1 A^T)^-1 + Omega, or (5.27) A^-T I A^-1 + Omega if Q = 0.

    Both forms are solved, never inverted explicitly: (5.27) by two LU solves with A^T, (5.26)
    through the Cholesky factors I = L L^T (so A I^-1 A^T = W^T W with W = L^-1 A^T) and
    Q + W^T W = C C^T.

    Parameters
    ----------
    info : array_like, shape (..., n, n)
        Information I_k on the state x_k. Positive definite where `q` is given; any symmetric
        PSD matrix (I_0 = 0 included) for (5.27).
    a : array_like, shape (..., n, n)
        Invertible transition matrix A of x_{k+1} = A x_k + B u_k + w_k.
    omega_full : array_like, shape (..., n, n)
        Measurement information Omega_{k+1} on the whole state x_{k+1}.
    q : array_like, shape (..., n, n), optional
        Process-noise covariance Q (positive semidefinite). None means Q = 0, eq. (5.27).

    Returns
    -------
    ndarray, shape (..., n, n)
        I_{k+1}, exactly symmetric.

    Raises
    ------
    ValueError
        If `q` is given and `info` is not positive definite ((5.26) needs I_k^-1).
    """
    a = np.asarray(a, dtype=float)
    if a.ndim < 2 or a.shape[-1] != a.shape[-2]:
        raise ValueError(f"`a` must have shape (..., n, n), found {a.shape}")
    n = a.shape[-1]
    info = _square("info", info, n)
    omega_full = _square("omega_full", omega_full, n)
    if q is None:
        left = np.linalg.solve(_swap(a), info)
        propagated = _swap(np.linalg.solve(_swap(a), _swap(left)))
    else:
        q = _square("q", q, n)
        try:
            chol = np.linalg.cholesky(info)
        except np.linalg.LinAlgError:
            raise ValueError(
                "(5.26) needs a positive definite `info`; use q=None for (5.27) with Q = 0"
            ) from None
        w = np.linalg.solve(chol, _swap(a))
        factor = np.linalg.cholesky(q + _swap(w) @ w)
        inv_factor = np.linalg.solve(factor, np.broadcast_to(np.eye(n), factor.shape))
        propagated = _swap(inv_factor) @ inv_factor
    out = propagated + omega_full
    return 0.5 * (out + _swap(out))


def _omega_sums(p_trk, q_tgt, dz, sigma) -> np.ndarray:
    """sum_i Omega^[i]_n per instant, shape (..., k, 2, 2)."""
    _check_positive("sigma", sigma)
    rel, d = _unit_vectors(p_trk, q_tgt, dz)
    u = rel / (sigma * d[..., None])
    return np.sum(u[..., :, None] * u[..., None, :], axis=-4)


def fim_a(info0, p_trk, q_tgt, dz, sigma) -> np.ndarray:
    """Spec 05 (5.29), (5.31)-(5.33): I_{A,k+1} = I_{A,k} + sum_i Omega^[i]_{k+1} from I_{A,0}.

    Model A (5.7): x = q, A = I_2, Q = 0; the target moves with a known velocity, which does not
    enter the information.

    Parameters
    ----------
    info0 : array_like, shape (..., 2, 2)
        Prior information I_{A,0} = P_{A,0}^-1 (zeros for no prior).
    p_trk : array_like, shape (..., p, k, 2)
        Tracker horizontal positions at the measurement instants n = 1..k, in metres.
    q_tgt : array_like, shape (..., k, 2)
        Target horizontal positions at the same instants.
    dz : float or array_like, shape (..., p)
        Depth offsets tracker minus target.
    sigma : float
        Range-noise standard deviation, in metres, > 0.

    Returns
    -------
    ndarray, shape (..., 2, 2)
        I_{A,k}, one block per target.
    """
    omegas = _omega_sums(p_trk, q_tgt, dz, sigma)
    info = _square("info0", info0, 2)
    for n in range(omegas.shape[-3]):
        info = info + omegas[..., n, :, :]
    return info


def fim_b(info0, p_trk, q_tgt, dz, sigma, ts) -> np.ndarray:
    """Spec 05 (5.34)-(5.37): I_{B,k+1} = A_B^-T I_{B,k} A_B^-1 + sum_i Diag(Omega^[i]_{k+1}, 0).

    Model B (5.9): x = [q; q-dot], A_B = [[I, T_s I], [0, I]], Q = 0; each step is
    `fim_step_linear` (5.27). The result is the information on the current state x_k.

    Parameters
    ----------
    info0 : array_like, shape (..., 4, 4)
        Prior information I_{B,0} = P_{B,0}^-1 (zeros for no prior).
    p_trk : array_like, shape (..., p, k, 2)
        Tracker horizontal positions at the measurement instants n = 1..k, in metres.
    q_tgt : array_like, shape (..., k, 2)
        Target horizontal positions at the same instants.
    dz : float or array_like, shape (..., p)
        Depth offsets tracker minus target.
    sigma : float
        Range-noise standard deviation, in metres, > 0.
    ts : float
        Sampling period T_s, in seconds.

    Returns
    -------
    ndarray, shape (..., 4, 4)
        I_{B,k}, one block per target.
    """
    omegas = _omega_sums(p_trk, q_tgt, dz, sigma)
    embedded = np.zeros(omegas.shape[:-2] + (4, 4))
    embedded[..., :2, :2] = omegas
    a_b = transition(ts, 2, 1)
    info = _square("info0", info0, 4)
    for n in range(omegas.shape[-3]):
        info = fim_step_linear(info, a_b, embedded[..., n, :, :])
    return info


def _gram(a: np.ndarray, b: np.ndarray, weight, sigma: float) -> np.ndarray:
    """G_D of §3.7: sum_i [[a^T D a, a^T D b], [a^T D b, b^T D b]] / sigma^2, D = diag(weight)."""
    wa = a * weight
    ab = np.sum(wa * b, axis=(-2, -1))
    g = np.stack(
        [
            np.stack([np.sum(wa * a, axis=(-2, -1)), ab], axis=-1),
            np.stack([ab, np.sum(b * weight * b, axis=(-2, -1))], axis=-1),
        ],
        axis=-2,
    )
    return g / sigma**2


def _cosine_pair(a, b) -> tuple[np.ndarray, np.ndarray]:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.ndim < 2 or a.shape != b.shape:
        raise ValueError(f"`a` and `b` must share a shape (..., p, k), found {a.shape}, {b.shape}")
    return a, b


def fim_closed_a(a, b, sigma) -> np.ndarray:
    """Spec 05 Lemma 5.1, (5.38)-(5.39): I_{A,k} = G_1 without a prior.

    Parameters
    ----------
    a, b : array_like, shape (..., p, k)
        Direction cosines of the trackers at the instants n = 1..k (`direction_cosines`).
    sigma : float
        Range-noise standard deviation, > 0.

    Returns
    -------
    ndarray, shape (..., 2, 2)
    """
    _check_positive("sigma", sigma)
    a, b = _cosine_pair(a, b)
    return _gram(a, b, 1.0, sigma)


def fim_closed_b(a, b, tau, sigma) -> np.ndarray:
    """Spec 05 Lemma 5.1, (5.40)-(5.41): I_{B,k} = [[G_1, -G_D1], [-G_D1, G_D2]] without a prior.

    Parameters
    ----------
    a, b : array_like, shape (..., p, k)
        Direction cosines of the trackers at the instants n = 1..k (`direction_cosines`).
    tau : array_like, shape (k,)
        Lags tau_n = (k - n) T_s (`measurement_lags`), D_1 = Diag(tau), D_2 = Diag(tau^2).
    sigma : float
        Range-noise standard deviation, > 0.

    Returns
    -------
    ndarray, shape (..., 4, 4)
    """
    _check_positive("sigma", sigma)
    a, b = _cosine_pair(a, b)
    tau = np.asarray(tau, dtype=float)
    if tau.shape != a.shape[-1:]:
        raise ValueError(f"`tau` must have shape ({a.shape[-1]},), found {tau.shape}")
    g0, g1, g2 = (_gram(a, b, tau**m, sigma) for m in range(3))
    return np.block([[g0, -g1], [-g1, g2]])


@dataclass(frozen=True, slots=True)
class InformationBound:
    """Spec 05 (5.49)/(5.50): the optimal information matrix of each target and its determinant.

    The joint bound of Theorem 5.3 is Diag_alpha of `matrix`; its determinant is the product of
    `det` over targets and its log-determinant the sum of `log_det`.
    """

    matrix: np.ndarray
    """Optimal information I-bar_k, shape (..., 2, 2) for model A or (..., 4, 4) for model B."""
    det: np.ndarray
    """det I-bar_k from its closed form (§4.2), shape (...)."""

    @property
    def log_det(self) -> np.ndarray:
        """ln det I-bar_k, shape (...); -inf where the bound is singular (model B, k = 1)."""
        with np.errstate(divide="ignore"):
            return np.log(self.det)


def _depth_sum(c) -> np.ndarray:
    """S_alpha = p - sum_i c^[i,alpha] (§4.2), over the last (tracker) axis of `c`."""
    c = np.asarray(c, dtype=float)
    if c.ndim < 1 or c.shape[-1] < 1:
        raise ValueError(f"`c` must have a tracker axis (..., p) with p >= 1, found {c.shape}")
    if np.any((c < 0.0) | (c > 1.0)):
        raise ValueError(f"depth ratios `c` must lie in [0, 1], found {c}")
    return np.sum(1.0 - c, axis=-1)


def bound_a(c, k: int, sigma: float) -> InformationBound:
    """Spec 05 (5.49), Theorems 5.1-5.3: I-bar_A = S sigma^-2 (k/2) I_2, det = (S k / 2 sigma^2)^2.

    Parameters
    ----------
    c : array_like, shape (..., p)
        Depth ratios c^[i,alpha] = (dz / d_max)^2 of the p trackers (`depth_ratio`); zeros at
        equal depth.
    k : int
        Number of measurement instants, >= 1.
    sigma : float
        Range-noise standard deviation, > 0.

    Returns
    -------
    InformationBound
        Matrices of shape (..., 2, 2).
    """
    _check_count("k", k, 1)
    _check_positive("sigma", sigma)
    scale = _depth_sum(c) * k / (2.0 * sigma**2)
    return InformationBound(scale[..., None, None] * np.eye(2), scale**2)


def bound_b(c, k: int, sigma: float, ts: float) -> InformationBound:
    """Spec 05 (5.50), Theorems 5.1-5.3: I-bar_B = S sigma^-2 I^o_B, I^o_B = ½[[k, D1], [D1, D2]].

    With Delta_1 = -T_s k (k - 1) / 2 and Delta_2 = T_s^2 (k - 1) k (2k - 1) / 6 (§4.1),
    det = (S / 2 sigma^2)^4 T_s^4 k^4 (k^2 - 1)^2 / 144.

    Parameters
    ----------
    c : array_like, shape (..., p)
        Depth ratios c^[i,alpha] of the p trackers (`depth_ratio`).
    k : int
        Number of measurement instants, >= 1 (the bound is singular at k = 1).
    sigma : float
        Range-noise standard deviation, > 0.
    ts : float
        Sampling period T_s, in seconds, > 0.

    Returns
    -------
    InformationBound
        Matrices of shape (..., 4, 4).
    """
    _check_count("k", k, 1)
    _check_positive("sigma", sigma)
    _check_positive("ts", ts)
    scale = _depth_sum(c) / (2.0 * sigma**2)
    delta1 = -ts * k * (k - 1) / 2.0
    delta2 = ts**2 * (k - 1) * k * (2 * k - 1) / 6.0
    unit = np.kron(np.array([[k, delta1], [delta1, delta2]]), np.eye(2))
    det = scale**4 * ts**4 * k**4 * (k * k - 1) ** 2 / 144.0
    return InformationBound(scale[..., None, None] * unit, det)


def joint_log_det(blocks) -> float:
    """Spec 05 §3.5: ln det Diag(I^[1], ..., I^[q]) = sum_alpha ln det I^[alpha].

    Parameters
    ----------
    blocks : array_like, shape (..., n, n)
        The per-target information blocks (any leading axes).

    Returns
    -------
    float
        The summed log-determinant; -inf when any block is singular.
    """
    sign, logdet = np.linalg.slogdet(np.asarray(blocks, dtype=float))
    if np.any(sign <= 0.0):
        return -np.inf
    return float(np.sum(logdet))


@dataclass(frozen=True, slots=True)
class GeometryResidual:
    """Spec 05 §4.3: how far a geometry is from the exact optimality conditions (E1), (E2).

    Both parts are 0 exactly when the geometry attains the bound of §4.2; `attains_bound_a`
    and `attains_bound_b` compare `worst` with the tolerance of T14.
    """

    e1: np.ndarray
    """(E1) max_{i,n} |s_n - (1 - c)|, shape (...)."""
    e2: np.ndarray
    """(E2) |sum_{i,n} (1 - c) tau_n^m e_n| / sum_{i,n} (1 - c) tau_n^m, shape (..., M): m = 0
    for model A (M = 1), m = 0, 1, 2 for model B (M = 3)."""

    @property
    def worst(self) -> np.ndarray:
        """The largest of the residuals, shape (...)."""
        return np.maximum(self.e1, np.max(self.e2, axis=-1))


def _residual(p_trk, q_tgt, dz, d_max: float, powers: int) -> GeometryResidual:
    rel, d = _unit_vectors(p_trk, q_tgt, dz)
    s = np.sum(rel * rel, axis=-1) / d**2
    weight = 1.0 - depth_ratio(dz, d_max)[..., None]  # (..., p, 1) against (..., p, k)
    e1 = np.max(np.abs(s - weight), axis=(-2, -1))
    # exp(j 2 gamma) = (x + j y)^2 / |x + j y|^2 without trigonometry; a tracker straight above
    # the target (zero horizontal vector) has s = 0, carries no horizontal information and adds 0
    z = rel[..., 0] + 1j * rel[..., 1]
    norm = np.abs(z) ** 2
    phasor = np.divide(z * z, norm, out=np.zeros_like(z), where=norm > 0.0)
    k = rel.shape[-2]
    # lags in units of T_s: tau^m appears in numerator and denominator, so T_s cancels
    lags = measurement_lags(k, 1.0)
    weight = np.broadcast_to(weight, phasor.shape)
    e2 = []
    for m in range(powers):
        w = weight * lags**m
        num = np.abs(np.sum(w * phasor, axis=(-2, -1)))
        den = np.sum(w, axis=(-2, -1))
        # den = 0 only where every weight is 0 (k = 1 with m >= 1), and then num = 0 as well
        e2.append(np.divide(num, den, out=np.zeros_like(num), where=den > 0.0))
    return GeometryResidual(e1, np.stack(e2, axis=-1))


def geometry_residual_a(p_trk, q_tgt, dz, d_max: float) -> GeometryResidual:
    """Spec 05 §4.3, model A: (E1) and (E2-A) sum_{i,n} (1 - c) exp(j 2 gamma_n) = 0.

    Parameters
    ----------
    p_trk : array_like, shape (..., p, k, 2)
        Tracker horizontal positions at the instants n = 1..k, in metres.
    q_tgt : array_like, shape (..., k, 2)
        Target horizontal positions at the same instants.
    dz : float or array_like, shape (..., p)
        Depth offsets tracker minus target.
    d_max : float
        Largest measurable range, in metres, > 0.

    Returns
    -------
    GeometryResidual
        With `e2` of shape (..., 1).
    """
    return _residual(p_trk, q_tgt, dz, d_max, 1)


def geometry_residual_b(p_trk, q_tgt, dz, d_max: float) -> GeometryResidual:
    """Spec 05 §4.3, model B: (E1) and (E2-B) sum_{i,n} (1 - c) tau_n^m exp(j 2 gamma_n) = 0.

    The conditions for m = 0, 1, 2 do not depend on T_s, which scales numerator and denominator
    of each normalised sum alike.

    Parameters
    ----------
    p_trk : array_like, shape (..., p, k, 2)
        Tracker horizontal positions at the instants n = 1..k, in metres.
    q_tgt : array_like, shape (..., k, 2)
        Target horizontal positions at the same instants.
    dz : float or array_like, shape (..., p)
        Depth offsets tracker minus target.
    d_max : float
        Largest measurable range, in metres, > 0.

    Returns
    -------
    GeometryResidual
        With `e2` of shape (..., 3), for m = 0, 1, 2.
    """
    return _residual(p_trk, q_tgt, dz, d_max, 3)


def attains_bound_a(p_trk, q_tgt, dz, d_max: float, rtol: float = GEOMETRY_RTOL) -> np.ndarray:
    """Spec 05 §4.3-§4.4 (T14): does the geometry attain det I_A = det I-bar_A (E1, E2-A)?

    Parameters
    ----------
    p_trk : array_like, shape (..., p, k, 2)
        Tracker horizontal positions at the instants n = 1..k, in metres.
    q_tgt : array_like, shape (..., k, 2)
        Target horizontal positions at the same instants.
    dz : float or array_like, shape (..., p)
        Depth offsets tracker minus target.
    d_max : float
        Largest measurable range, in metres, > 0.
    rtol : float
        Tolerance on the residuals (module docstring), default 1e-6.

    Returns
    -------
    ndarray of bool, shape (...)
        One answer per target.
    """
    return geometry_residual_a(p_trk, q_tgt, dz, d_max).worst <= rtol


def attains_bound_b(p_trk, q_tgt, dz, d_max: float, rtol: float = GEOMETRY_RTOL) -> np.ndarray:
    """Spec 05 §4.3-§4.4 (T14): does the geometry attain det I_B = det I-bar_B (E1, E2-B)?

    Parameters
    ----------
    p_trk : array_like, shape (..., p, k, 2)
        Tracker horizontal positions at the instants n = 1..k, in metres.
    q_tgt : array_like, shape (..., k, 2)
        Target horizontal positions at the same instants.
    dz : float or array_like, shape (..., p)
        Depth offsets tracker minus target.
    d_max : float
        Largest measurable range, in metres, > 0.
    rtol : float
        Tolerance on the residuals (module docstring), default 1e-6.

    Returns
    -------
    ndarray of bool, shape (...)
        One answer per target.
    """
    return geometry_residual_b(p_trk, q_tgt, dz, d_max).worst <= rtol
