"""Reference formulas of spec 06 that the inlined DEC path is held to (tests/dec/test_pinned.py).

`etcsim.dec.agent.DecTracker` evaluates the right-hand side and the control law inlined, for
speed (tools/bench/dec.py); these are the same equations written plainly, one per thesis
equation: S(omega), e_p (6.19), the kinematic law (6.25)/(6.29)/(6.50), R(psi) and p' (6.1),
Rodrigues' attitude step, the coordination laws (6.44)/(6.51)/(6.70)/(6.79), the extrapolated
copy (spec 06 §4, §6.2), the disagreement (6.54)-(6.57) and p_d (6.36).
"""

from __future__ import annotations

import numpy as np

from etcsim.dec.kinematics import reorthonormalise


def skew(omega) -> np.ndarray:
    """S(omega) with S(omega) a = omega x a in 3-D; [[0, -w], [w, 0]] for a scalar yaw rate."""
    if np.ndim(omega) == 0:
        w = float(omega)
        return np.array([[0.0, -w], [w, 0.0]])
    w1, w2, w3 = np.asarray(omega, dtype=float)
    return np.array([[0.0, -w3, w2], [w3, 0.0, -w1], [-w2, w1, 0.0]])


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


def rotation_2d(psi: float) -> np.ndarray:
    """R(psi) of Remark 6.1, body to inertial."""
    c, s = np.cos(psi), np.sin(psi)
    return np.array([[c, -s], [s, c]])


def position_rate(rotation: np.ndarray, v1: float) -> np.ndarray:
    """p' = R [v1, 0(, 0)]^T (6.1): the surge speed along the body's first axis."""
    rotation = np.asarray(rotation, dtype=float)
    return rotation[:, 0] * v1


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


def correction_speed(gamma: float, neighbours, k_c: float) -> float:
    """v_c = -k_c sum_j (gamma - g_j), (6.44) with the true g_j, (6.70) with the copies."""
    g = np.asarray(neighbours, dtype=float)
    return float(-k_c * np.sum(gamma - g))


def correction_rate(gamma_dot: float, neighbour_rates, k_c: float) -> float:
    """dv_c/dt = -k_c sum_j (gamma' - g_j'): (6.51), or (6.79) with every g_j' = bar-omega."""
    g = np.asarray(neighbour_rates, dtype=float)
    return float(-k_c * np.sum(gamma_dot - g))


def extrapolate(gamma_n: float, rate: float, t_n: float, t) -> np.ndarray | float:
    """The copy gamma-hat(t) = gamma(t_n) + rate (t - t_n) of a message stamped t_n."""
    return gamma_n + rate * (np.asarray(t, dtype=float) - t_n)


def disagreement(gamma: np.ndarray, r: np.ndarray) -> np.ndarray:
    """xi = Pi gamma with Pi = I - 1 r^T (6.54)-(6.57): zero iff all gamma_i agree.

    Parameters
    ----------
    gamma : ndarray, shape (N,) or (k, N)
        Path parameters (over time).
    r : ndarray, shape (N,)
        Left eigenvector of the Laplacian, r^T L = 0, sum(r) = 1 (Lemma 2.1).
    """
    gamma = np.asarray(gamma, dtype=float)
    return gamma - (gamma @ np.asarray(r, dtype=float))[..., None]


def desired(curve, gamma: float, q) -> np.ndarray:
    """p_d = r(gamma) + q (6.36), with q the target's (estimated) position."""
    return curve.position(gamma) + np.asarray(q, dtype=float)
