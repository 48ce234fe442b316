"""Tracker kinematics of spec 06 §1.1, (6.1)-(6.4) and Remark 6.1: under-actuated vehicles.

The body velocity is [v1, 0, 0] (no sway or heave): p' = R [v1, 0, 0]^T and R' = R S(omega) in
3-D, with u = [v1, omega_1, omega_2, omega_3]; in 2-D p' = v1 [cos psi, sin psi], psi' = omega_3,
u = [v1, omega_3]. The 3-D attitude is a rotation matrix, which avoids the Euler-angle
singularity at theta = +-pi/2: the simulator integrates its nine entries with the rest of the
state, R' = R S(omega) inlined in `etcsim.dec.agent.DecTracker.derivative`, and
re-orthonormalises it (`reorthonormalise`) at every hook (spec 06 §1.1 ASSUMPTION).
`rotation_2d`, `position_rate` and `attitude_step` (Rodrigues' formula for a body rate held over
a step) are the formulas that tests/dec/test_pinned.py holds that inlined path to.
"""

from __future__ import annotations

import numpy as np

from etcsim.dec.control import skew

__all__ = ["attitude_step", "position_rate", "reorthonormalise", "rotation_2d"]


def rotation_2d(psi: float) -> np.ndarray:
    """R(psi) of Remark 6.1, body to inertial."""
    c, s = np.cos(psi), np.sin(psi)
    return np.array([[c, -s], [s, c]])


def position_rate(rotation: np.ndarray, v1: float) -> np.ndarray:
    """p' = R [v1, 0(, 0)]^T (6.1): the surge speed along the body's first axis."""
    rotation = np.asarray(rotation, dtype=float)
    return rotation[:, 0] * v1


def reorthonormalise(rotation: np.ndarray) -> np.ndarray:
    """The rotation nearest to `rotation` in the Frobenius norm: U V^T of its SVD, det +1."""
    u, _, vt = np.linalg.svd(np.asarray(rotation, dtype=float))
    if np.linalg.det(u @ vt) < 0:
        u[:, -1] = -u[:, -1]
    return u @ vt


def attitude_step(rotation: np.ndarray, omega, h: float) -> np.ndarray:
    """R(t + h) = R(t) exp(h S(omega)) for a body rate held over h (Rodrigues), re-orthonormalised.

    Parameters
    ----------
    rotation : ndarray, shape (3, 3)
        R(t).
    omega : array_like, shape (3,)
        Body angular velocity [omega_1, omega_2, omega_3] (roll, pitch, yaw rates), rad/s.
    h : float
        Step, s.
    """
    w = np.asarray(omega, dtype=float) * h
    angle = float(np.linalg.norm(w))
    k = skew(w)
    if angle < 1e-12:
        step = np.eye(3) + k
    else:
        step = np.eye(3) + np.sin(angle) / angle * k + (1 - np.cos(angle)) / angle**2 * (k @ k)
    return reorthonormalise(np.asarray(rotation, dtype=float) @ step)
