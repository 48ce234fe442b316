"""Trajectory tracking of spec 06 §3: the input matrix Delta, the errors and the kinematic law.

The tracker's body velocity is [v1, 0, 0] (under-actuated, (6.1)-(6.4)); with a constant
look-ahead vector epsilon the identity [v1, 0, 0]^T - S(omega) epsilon = Delta u defines Delta
((6.20)-(6.21)), full row rank iff epsilon_1 != 0 (spec 06 §3.1: det(Delta Delta^T) =
epsilon_1^2 ||epsilon||^2 in 3-D, det Delta = -epsilon_1 in 2-D). Inputs are u = [v1, omega_3] in
2-D and u = [v1, omega_1, omega_2, omega_3] in 3-D.
"""

from __future__ import annotations

import numpy as np

__all__ = ["input_matrix", "right_inverse"]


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
