"""Coordination layer (spec 03 §3) and the solvability conditions of §2 and §4.4.

With a constant desired speed v_d = c the time-like variable (3.21) is z = gamma / c, and the
correction speed (3.26) is v_c,i = -k_c tanh(mu sum_j a_ij (z_i - zhat_ij)).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "condition_margins",
    "correction_speed",
    "min_inter_event_time",
    "quiescent_spread_factor",
]


def correction_speed(gamma_i, estimates, weights, v_d, k_c, mu):
    """(3.26): v_c = -k_c tanh(mu sum_j a_ij (gamma_i - gammahat_ij) / v_d); works on arrays."""
    s = sum(a * (gamma_i - est) for a, est in zip(weights, estimates, strict=True)) / v_d
    return -k_c * np.tanh(mu * s)


def condition_margins(paths, gammas, *, v_d, k_c, u_min, u_max, r_max, v_max, k1, k2, k3):
    """Margins of Condition 3.1 (C1.1-C1.3), (3.24), (3.44) and (3.46); each must be >= 0.

    `gammas` are the parameter values at which the (possibly varying) path geometry is sampled.
    Returns a dict name -> margin, one entry per check and vehicle (1-based in the name).
    """
    margins = {"C1.1 v_d > 0": v_d}
    kg_max_all = 0.0
    for i, path in enumerate(paths, start=1):
        geo = path.sample(np.asarray(gammas, dtype=float))
        g, kappa = geo[2], geo[3]
        g_min, g_max = float(g.min()), float(g.max())
        kg = float(np.abs(kappa * g).max())
        kg_max_all = max(kg_max_all, kg)
        c_u = float(min((g * v_d - u_min).min(), (u_max - g * v_d).min()))
        margins[f"C1.2 c_u > 0 (vehicle {i})"] = c_u
        margins[f"C1.3 |kappa g v_d| < r_max (vehicle {i})"] = r_max - kg * v_d
        margins[f"(3.24) k_c <= c_u / g_max (vehicle {i})"] = c_u / g_max - k_c
        margins[f"(3.46a) k1 <= v_max g_min - (v_d + k_c) g_max (vehicle {i})"] = (
            v_max * g_min - (v_d + k_c) * g_max - k1[i - 1]
        )
        margins[f"(3.46b) k3 u_max / 2 + k2 <= r_max - |kappa g| v_max (vehicle {i})"] = (
            r_max - kg * v_max - (0.5 * k3 * u_max + k2)
        )
    margins["(3.44) v_d + k_c < v_max"] = v_max - (v_d + k_c)
    upper = r_max / kg_max_all if kg_max_all > 0 else math.inf
    margins["(3.44) v_max < r_max / max|kappa g|"] = upper - v_max
    return margins


def quiescent_spread_factor(adjacency: np.ndarray) -> float:
    """c_G of spec 03 C9: max over s in {-1, 1}^N of range(-L^+ A s); 6 for the path P5."""
    import itertools

    lap = np.diag(adjacency.sum(axis=1)) - adjacency
    pinv = np.linalg.pinv(lap)
    best = 0.0
    for signs in itertools.product((-1.0, 1.0), repeat=len(adjacency)):
        v = -pinv @ adjacency @ np.array(signs)
        best = max(best, float(v.max() - v.min()))
    return best


def min_inter_event_time(b: float, threshold, t_k: float) -> float:
    """Sharper Zeno bound of spec 03 §3.6 for constant v_d: the root tau* of b tau = eta(t_k + tau).

    After an event at t_k the error |gamma - gammahat| grows at most at rate b (k_c for the ideal
    coordination model, v_max + v_d for the full loop), so the next event is at least tau* later.
    """
    from scipy.optimize import brentq

    def gap(tau):
        return b * tau - float(threshold(t_k + tau))

    hi = float(threshold.upper) / b + 1.0
    return float(brentq(gap, 0.0, hi, xtol=1e-14))
