"""Range measurements: the range, its Jacobians and the squared-range signals (spec 04 §2.3, §5).

Arrays follow numpy broadcasting with the spatial axis last: positions of shape (n,) or
(..., n) give ranges of shape () or (...). The tracker is p, the target q (spec 04 §1); for
single-beacon navigation pass p = 0 and q = rho = vehicle minus beacon (spec 04 (4.63)). A known
depth offset dz between tracker and target (spec 05 (5.12), spec 06 Remark 6.3) enters as a
fixed extra coordinate; dz = 0 is the plain range (4.5).
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "range_difference_signal",
    "range_jacobian",
    "range_state_jacobian",
    "slant_range",
    "squared_range_signal",
]


def slant_range(p: np.ndarray, q: np.ndarray, depth_offset: float = 0.0) -> np.ndarray:
    """Spec 04 (4.5) r = ||p - q||; with depth offset dz, spec 05 (5.12) sqrt(||p - q||^2 + dz^2).

    Parameters
    ----------
    p : array_like, shape (..., n)
        Tracker position(s).
    q : array_like, shape (..., n)
        Target position(s).
    depth_offset : float or array_like, shape (...)
        Known offset dz along the axis not in the model (tracker depth minus target depth).

    Returns
    -------
    ndarray, shape (...)
    """
    d = np.asarray(p, dtype=float) - np.asarray(q, dtype=float)
    return np.sqrt(np.einsum("...i,...i->...", d, d) + np.square(depth_offset))


def range_jacobian(p: np.ndarray, q: np.ndarray, depth_offset: float = 0.0) -> np.ndarray:
    """Spec 04 §7.1, spec 05 §5.2: the gradient dr/dq = (q - p)^T / r with respect to the target.

    Parameters
    ----------
    p : array_like, shape (..., n)
        Tracker position(s).
    q : array_like, shape (..., n)
        Target position(s).
    depth_offset : float or array_like, shape (...)
        Known depth offset dz; r includes it.

    Returns
    -------
    ndarray, shape (..., n)

    Raises
    ------
    ValueError
        Where the range is zero (the gradient is undefined there; spec 04 §7.1 skips such
        updates, so a filter checks the range before it linearises).
    """
    r = slant_range(p, q, depth_offset)
    if np.any(r == 0.0):
        raise ValueError("range jacobian is undefined at zero range (tracker on the target)")
    diff = np.asarray(q, dtype=float) - np.asarray(p, dtype=float)
    return diff / r[..., None]


def range_state_jacobian(
    p: np.ndarray, x: np.ndarray, dim: int, depth_offset: float = 0.0
) -> np.ndarray:
    """Spec 04 §7.1-§7.2: H = [(q - p)^T / r, 0, ..., 0] for a state x = (q, v, a, ...).

    Parameters
    ----------
    p : array_like, shape (n,)
        Tracker position.
    x : array_like, shape (m,)
        Target state whose first `dim` entries are the position q (m = 2n for constant
        velocity, 3n for constant acceleration).
    dim : int
        Spatial dimension n; needed because m alone is ambiguous (6 is 2-D CA or 3-D CV).
    depth_offset : float
        Known depth offset dz.

    Returns
    -------
    ndarray, shape (1, m)
        The measurement row of a filter.
    """
    x = np.asarray(x, dtype=float)
    if x.ndim != 1 or x.size % dim:
        raise ValueError(f"state of shape {x.shape} is not a stack of {dim}-vectors")
    row = np.zeros((1, x.size))
    row[0, :dim] = range_jacobian(p, x[:dim], depth_offset)
    return row


def squared_range_signal(r: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Spec 04 (S1): the known signal y = r^2 - ||p||^2, which equals ||q||^2 - 2 p^T q.

    Every single-tracker regressor starts from it (§4.0); with p = lambda it is the navigation
    signal of Method 1, (4.67).

    Parameters
    ----------
    r : array_like, shape (...)
        Range(s).
    p : array_like, shape (..., n)
        Tracker position(s) at the same instants.

    Returns
    -------
    ndarray, shape (...)
    """
    p = np.asarray(p, dtype=float)
    return np.square(np.asarray(r, dtype=float)) - np.einsum("...i,...i->...", p, p)


def range_difference_signal(
    r1: np.ndarray, r2: np.ndarray, p1: np.ndarray, p2: np.ndarray
) -> np.ndarray:
    """Spec 04 (4.51): y = r1^2 - r2^2 + ||p2||^2 - ||p1||^2, which equals 2 (p2 - p1)^T q.

    Parameters
    ----------
    r1, r2 : array_like, shape (...)
        Simultaneous ranges of trackers 1 and 2.
    p1, p2 : array_like, shape (..., n)
        Their positions at the same instants.

    Returns
    -------
    ndarray, shape (...)
    """
    return squared_range_signal(r1, p1) - squared_range_signal(r2, p2)
