"""Trajectory tracking of spec 06 §3: the input matrix Delta, the errors and the kinematic law.

The tracker's body velocity is [v1, 0, 0] (under-actuated, (6.1)-(6.4)); with a constant
look-ahead vector epsilon the identity [v1, 0, 0]^T - S(omega) epsilon = Delta u defines Delta
((6.20)-(6.21)), full row rank iff epsilon_1 != 0 (spec 06 §3.1: det(Delta Delta^T) =
epsilon_1^2 ||epsilon||^2 in 3-D, det Delta = -epsilon_1 in 2-D). Inputs are u = [v1, omega_3] in
2-D and u = [v1, omega_1, omega_2, omega_3] in 3-D.
"""

from __future__ import annotations

import numpy as np

__all__ = ["input_matrix", "kinematic_law", "position_error", "right_inverse", "skew"]


def skew(omega) -> np.ndarray:
    """S(omega) with S(omega) a = omega x a in 3-D; [[0, -w], [w, 0]] for a scalar yaw rate."""
    if np.ndim(omega) == 0:
        w = float(omega)
        return np.array([[0.0, -w], [w, 0.0]])
    w1, w2, w3 = np.asarray(omega, dtype=float)
    return np.array([[0.0, -w3, w2], [w3, 0.0, -w1], [-w2, w1, 0.0]])


def input_matrix(epsilon) -> np.ndarray:
    """Delta of (6.21): 2 x 2 in 2-D, 3 x 4 in 3-D.

    Raises
    ------
    ValueError
        If epsilon_1 = 0 (Delta loses rank, spec 06 §3.1) or epsilon is not a 2- or 3-vector.
    """
    e = np.asarray(epsilon, dtype=float)
    if e.shape not in ((2,), (3,)):
        raise ValueError(f"`epsilon` must be a 2- or 3-vector, found shape {e.shape}")
    if e[0] == 0.0:
        raise ValueError(
            "`epsilon` must have epsilon_1 != 0, else Delta is singular (spec 06 §3.1)"
        )
    if e.size == 2:
        return np.array([[1.0, e[1]], [0.0, -e[0]]])
    return np.array([[1.0, 0.0, -e[2], e[1]], [0.0, e[2], 0.0, -e[0]], [0.0, -e[1], e[0], 0.0]])


def right_inverse(delta: np.ndarray) -> np.ndarray:
    """Delta-bar = Delta^T (Delta Delta^T)^-1 (spec 06 §3.2); Delta^-1 in 2-D."""
    return np.linalg.solve(delta @ delta.T, delta).T


def position_error(rotation, p, r_gamma, q, epsilon) -> np.ndarray:
    """e_p = R^T (p - r(gamma) - q) - epsilon (6.19), (6.59): with q-hat it is e_p-hat."""
    rotation = np.asarray(rotation, dtype=float)
    return rotation.T @ (np.asarray(p) - np.asarray(r_gamma) - np.asarray(q)) - np.asarray(epsilon)


def kinematic_law(delta_bar, rotation, tangent, omega_d, v_hat, e_p, k_p) -> np.ndarray:
    """u = Delta-bar (R^T (r'(gamma) omega_d + v-hat) - K_p e_p) ((6.25), (6.29), (6.50)).

    Parameters
    ----------
    delta_bar : ndarray, shape (m, d)
        Right inverse of Delta.
    rotation : ndarray, shape (d, d)
        R, body to inertial.
    tangent : ndarray, shape (d,)
        r'(gamma).
    omega_d : float
        Desired path speed bar-omega + v_c (6.45).
    v_hat : ndarray, shape (d,)
        Estimated target velocity.
    e_p : ndarray, shape (d,)
        Estimated position error e_p-hat.
    k_p : ndarray, shape (d, d)
        Positive definite gain.
    """
    rotation = np.asarray(rotation, dtype=float)
    feed = rotation.T @ (np.asarray(tangent) * omega_d + np.asarray(v_hat))
    return np.asarray(delta_bar) @ (feed - np.asarray(k_p) @ np.asarray(e_p))
