"""Kinematic target models: the transition Phi(dt) and the process noise of each spec's convention.

A state of polynomial degree k (spec 04 §2.1 and §4.5: fixed target 0, constant velocity 1,
constant acceleration 2) in dimension n stacks k + 1 blocks of n entries, x = (q, v, a, ...),
and dx/dt = A x with the nilpotent A that shifts each block into the one above. Its exact
transition is the finite Taylor series Phi(dt) = sum_j (A dt)^j / j!, block (i, j) equal to
dt^(j-i) / (j-i)! I_n.

The three chapters discretise the process noise differently, and each convention has its own
function here, so a filter always names the one it uses:

* `scaled_sample_noise`, spec 04 §7: a covariance tabulated per sample of the nominal period T_s,
  scaled linearly, Q_d = Q dt / T_s.
* `white_noise_acceleration`, spec 05 §5.2: continuous white noise of intensity q-tilde on the
  highest derivative (white acceleration for constant velocity, white jerk for constant
  acceleration), Q_d = q-tilde int_0^dt Phi(s) G G^T Phi(s)^T ds.
* `substep_noise`, spec 06 §5.2: a covariance tabulated per filter sub-step h, added at each of
  the M = dt / h sub-steps, Q_ep = sum_{m<M} Phi(h)^m Q Phi(h)^mT.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "scaled_sample_noise",
    "state_dim",
    "substep_noise",
    "transition",
    "white_noise_acceleration",
]


def _check(dt: float, dim: int, degree: int) -> None:
    if not dt >= 0.0:
        raise ValueError(f"time step `dt` must be >= 0, found {dt}")
    if dim < 1:
        raise ValueError(f"spatial dimension `dim` must be >= 1, found {dim}")
    if degree < 0:
        raise ValueError(f"polynomial degree `degree` must be >= 0, found {degree}")


def state_dim(dim: int, degree: int) -> int:
    """State size (k + 1) n of a degree-k kinematic model in n dimensions (spec 04 §2.1 table).

    Parameters
    ----------
    dim : int
        Spatial dimension n.
    degree : int
        Polynomial degree k: 0 fixed, 1 constant velocity, 2 constant acceleration.
    """
    return (degree + 1) * dim


def transition(dt: float, dim: int, degree: int) -> np.ndarray:
    """Spec 04 §7.1-§7.2, spec 05 (5.9), spec 06 (6.6): Phi(dt), blocks dt^(j-i)/(j-i)! I_n.

    Degree 1 gives [[I, dt I], [0, I]] and degree 2 adds the dt^2/2 I block; Phi(a) Phi(b) =
    Phi(a + b).

    Parameters
    ----------
    dt : float
        Time step in seconds, >= 0.
    dim : int
        Spatial dimension n.
    degree : int
        Polynomial degree k: 0 fixed, 1 constant velocity, 2 constant acceleration.

    Returns
    -------
    ndarray, shape ((k + 1) n, (k + 1) n)
    """
    _check(dt, dim, degree)
    blocks = np.zeros((degree + 1, degree + 1))
    for i in range(degree + 1):
        for j in range(i, degree + 1):
            blocks[i, j] = dt ** (j - i) / math.factorial(j - i)
    return np.kron(blocks, np.eye(dim))


def scaled_sample_noise(q_sample: np.ndarray, dt: float, ts_nominal: float) -> np.ndarray:
    """Spec 04 §7: Q_d = Q dt / T_s, with Q the covariance per sample of the nominal period T_s.

    The spec 04 tables (§9: Example 1 EKF Q = 1e-5 diag(10, 10, 1, 1), KF-LTV Q per z entry) are
    of this kind; any state layout is accepted.

    Parameters
    ----------
    q_sample : array_like, shape (m, m)
        Process-noise covariance per nominal sample.
    dt : float
        Time step in seconds, >= 0.
    ts_nominal : float
        Nominal sample period T_s in seconds, > 0.

    Returns
    -------
    ndarray, shape (m, m)
    """
    q = np.asarray(q_sample, dtype=float)
    if q.ndim != 2 or q.shape[0] != q.shape[1]:
        raise ValueError(f"`q_sample` must be a square matrix, found shape {q.shape}")
    if not dt >= 0.0:
        raise ValueError(f"time step `dt` must be >= 0, found {dt}")
    if not ts_nominal > 0.0:
        raise ValueError(f"nominal period `ts_nominal` must be > 0, found {ts_nominal}")
    return q * (dt / ts_nominal)


def white_noise_acceleration(q_tilde: float, dt: float, dim: int, degree: int) -> np.ndarray:
    """Spec 05 §5.2: continuous white noise on the highest derivative, Q_d = q~ int Phi G G^T Phi^T.

    Entry (i, j) of the block pattern is q~ dt^(2k+1-i-j) / ((k-i)! (k-j)! (2k+1-i-j)); for
    constant velocity (k = 1) this is q~ [[dt^3/3, dt^2/2], [dt^2/2, dt]] (x) I_n, spec 05's Q_B,
    and for constant acceleration (k = 2) the white-jerk matrix with dt^5/20 in the corner.

    Parameters
    ----------
    q_tilde : float
        Power spectral density of the white noise, in (unit of the k-th derivative)^2 s; spec 05
        proposes 1e-5 m^2/s^3 for constant velocity. >= 0.
    dt : float
        Time step in seconds, >= 0.
    dim : int
        Spatial dimension n.
    degree : int
        Polynomial degree k >= 1 (the noise drives the k-th derivative).

    Returns
    -------
    ndarray, shape ((k + 1) n, (k + 1) n)
    """
    _check(dt, dim, degree)
    if degree < 1:
        raise ValueError(f"white noise drives a derivative: `degree` must be >= 1, found {degree}")
    if not q_tilde >= 0.0:
        raise ValueError(f"noise intensity `q_tilde` must be >= 0, found {q_tilde}")
    k = degree
    blocks = np.empty((k + 1, k + 1))
    for i in range(k + 1):
        for j in range(k + 1):
            p = 2 * k + 1 - i - j
            blocks[i, j] = dt**p / (math.factorial(k - i) * math.factorial(k - j) * p)
    return q_tilde * np.kron(blocks, np.eye(dim))


def substep_noise(
    q_step: np.ndarray, dt: float, dt_sub: float, dim: int, degree: int
) -> np.ndarray:
    """Spec 06 §5.2: Q_ep = sum_{m<M} Phi(h)^m Q Phi(h)^mT for M = dt / h sub-steps of Q each.

    One step with Phi(dt) and Q_ep equals M sub-steps P <- Phi(h) P Phi(h)^T + Q. Spec 06's
    2-D table Q = 1e-3 diag(1, 1, 0.1, 0.1) with h = 0.1 s and dt = 2 s gives, per axis,
    [[0.02247, 0.0019], [0.0019, 0.002]].

    Parameters
    ----------
    q_step : array_like, shape ((k + 1) n, (k + 1) n)
        Process-noise covariance added at each sub-step.
    dt : float
        Time step in seconds: an integer multiple of `dt_sub` (to 1e-9 relative), >= 0.
    dt_sub : float
        Sub-step h in seconds, > 0.
    dim : int
        Spatial dimension n.
    degree : int
        Polynomial degree k.

    Returns
    -------
    ndarray, shape ((k + 1) n, (k + 1) n)
    """
    _check(dt, dim, degree)
    size = state_dim(dim, degree)
    q = np.asarray(q_step, dtype=float)
    if q.shape != (size, size):
        raise ValueError(f"`q_step` must have shape ({size}, {size}), found {q.shape}")
    if not dt_sub > 0.0:
        raise ValueError(f"sub-step `dt_sub` must be > 0, found {dt_sub}")
    steps = round(dt / dt_sub)
    if abs(steps * dt_sub - dt) > 1e-9 * max(dt, dt_sub):
        raise ValueError(f"time step {dt} s is not a multiple of the sub-step {dt_sub} s")
    phi = transition(dt_sub, dim, degree)
    total, power = np.zeros((size, size)), np.eye(size)
    for _ in range(steps):
        total += power @ q @ power.T
        power = phi @ power
    return total
