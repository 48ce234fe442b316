"""Coordination of the path parameters, spec 06 §4 and §6.2: (6.44), (6.51), (6.70), (6.79).

Tracker i corrects its path speed with the consensus law v_c = -k_c sum_j (gamma_i - g_j) over
its in-neighbours j (unweighted sums, spec 06 §1.4), where g_j is gamma_j itself under
continuous communication (6.44) or the copy gamma-hat_j it holds under periodic or event-triggered
communication (6.70). The copy is extrapolated from the last message (spec 06 §4: gamma(t_n) +
gamma'(t_n)(t - t_n); §6.2 with delay compensation: gamma(t_n) + bar-omega (t - t_n)).
"""

from __future__ import annotations

import numpy as np

__all__ = ["correction_rate", "correction_speed", "disagreement", "extrapolate"]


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
