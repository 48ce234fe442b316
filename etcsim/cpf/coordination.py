"""Coordination layer (spec 03 §3) and the solvability conditions of §2 and §4.4.

With a constant desired speed v_d = c the time-like variable (3.21) is z = gamma / c, and the
correction speed (3.26) is v_c,i = -k_c tanh(mu sum_j a_ij (z_i - zhat_ij)).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "DesiredSpeed",
    "condition_margins",
    "correction_speed",
    "min_inter_event_time",
    "quiescent_spread_factor",
    "tau_min",
]


def correction_speed(gamma_i, estimates, weights, speed, k_c, mu):
    """(3.26): v_c = -k_c tanh(mu sum_j a_ij (z(gamma_i) - z(gammahat_ij))); works on arrays.

    `speed` is the `DesiredSpeed`, whose z is (3.21)/(3.27).
    """
    z_i = speed.z(gamma_i)
    s = sum(a * (z_i - speed.z(est)) for a, est in zip(weights, estimates, strict=True))
    return -k_c * np.tanh(mu * s)


def condition_margins(paths, gammas, *, speed, k_c, u_min, u_max, r_max, v_max, k1, k2, k3):
    """Margins of Condition 3.1 (C1.1-C1.3), (3.24), (3.44) and (3.46); each must be >= 0.

    `gammas` are the parameter values at which the path geometry and the desired speed
    (`DesiredSpeed`) are sampled. Returns a dict name -> margin, one entry per check and vehicle
    (1-based in the name).
    """
    gammas = np.asarray(gammas, dtype=float)
    v_d = np.asarray(speed(gammas), dtype=float)
    v_d_max = float(v_d.max())
    margins = {"C1.1 v_d > 0": float(v_d.min())}
    kg_max_all = 0.0
    for i, path in enumerate(paths, start=1):
        geo = path.sample(np.asarray(gammas, dtype=float))
        g, kappa = geo[2], geo[3]
        g_min, g_max = float(g.min()), float(g.max())
        kg = float(np.abs(kappa * g).max())
        kg_max_all = max(kg_max_all, kg)
        c_u = float(min((g * v_d - u_min).min(), (u_max - g * v_d).min()))
        margins[f"C1.2 c_u > 0 (vehicle {i})"] = c_u
        margins[f"C1.3 |kappa g v_d| < r_max (vehicle {i})"] = r_max - float(
            np.abs(kappa * g * v_d).max()
        )
        margins[f"(3.24) k_c <= c_u / g_max (vehicle {i})"] = c_u / g_max - k_c
        margins[f"(3.46a) k1 <= v_max g_min - (v_d + k_c) g_max (vehicle {i})"] = (
            v_max * g_min - (v_d_max + k_c) * g_max - k1[i - 1]
        )
        margins[f"(3.46b) k3 u_max / 2 + k2 <= r_max - |kappa g| v_max (vehicle {i})"] = (
            r_max - kg * v_max - (0.5 * k3 * u_max + k2)
        )
    margins["(3.44) v_d + k_c < v_max"] = v_max - (v_d_max + k_c)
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


class DesiredSpeed:
    """The desired speed v_d(gamma) of the path parameters, its time-like variable and its flow.

    Constant (``value``) or an expression in ``gamma`` (spec 03 §8.2 ``desired_speed``). For a
    constant, z = gamma / c (3.21) and the nominal flow is gamma0 + c t exactly. For an expression,
    z is tabulated by the trapezoid rule on a fine grid over ``span`` (and interpolated, also in
    CasADi as a B-spline), and the flow is integrated by solve_ivp.

    Parameters
    ----------
    value : float
        The constant speed, used when `expression` is None.
    expression : str, optional
        v_d(gamma) in the safe expression language.
    lipschitz : float
        Lipschitz constant L of v_d (0 for a constant).
    span : (float, float)
        The range of gamma the mission can reach.
    """

    def __init__(self, value: float, expression: str | None, lipschitz: float, span) -> None:
        from etcsim.expressions import compile_expression

        self.constant = None if expression is not None else float(value)
        self.lipschitz = 0.0 if expression is None else float(lipschitz)
        if expression is None:
            self._fn = lambda g: (
                np.full(np.shape(g), self.constant) if np.ndim(g) else self.constant
            )
            self.v_min = self.v_max = self.constant
            return
        numeric = compile_expression(expression, ["gamma"])
        self._fn = lambda g: np.broadcast_to(numeric(np.asarray(g, float)), np.shape(g)) * 1.0
        self._symbolic = compile_expression(expression, ["gamma"], backend="casadi")
        lo, hi = min(span[0], 0.0), max(span[1], 0.0)
        self._grid = np.linspace(lo, hi, 4001)
        v = self._fn(self._grid)
        self.v_min, self.v_max = float(v.min()), float(v.max())
        if self.v_min <= 0:
            return
        inv = 1.0 / v
        table = np.concatenate([[0.0], np.cumsum(0.5 * (inv[1:] + inv[:-1]) * np.diff(self._grid))])
        self._table = table - np.interp(0.0, self._grid, table)

    def __call__(self, gamma):
        """v_d(gamma), scalar or array."""
        return self._fn(gamma)

    def symbolic(self, gamma):
        """v_d(gamma) for a CasADi symbol."""
        return self.constant if self.constant is not None else self._symbolic(gamma)

    def z(self, gamma):
        """(3.21): z = integral_0^gamma ds / v_d(s), scalar or array."""
        if self.constant is not None:
            return np.asarray(gamma) / self.constant
        return np.interp(gamma, self._grid, self._table)

    def z_symbolic(self, gamma):
        """z(gamma) for a CasADi symbol (B-spline of the table for an expression)."""
        if self.constant is not None:
            return gamma / self.constant
        import casadi as ca

        if not hasattr(self, "_spline"):
            self._spline = ca.interpolant("z", "bspline", [self._grid], self._table)
        return self._spline(gamma)

    def flow(self, gamma0: float, dt: float) -> float:
        """Phi(dt; gamma0) of gamma' = v_d(gamma): the delay compensation (3.36)."""
        if self.constant is not None:
            return gamma0 + self.constant * dt
        if dt <= 0:
            return gamma0
        from scipy.integrate import solve_ivp

        sol = solve_ivp(lambda t, g: self._fn(g), (0.0, dt), [gamma0], rtol=1e-12, atol=1e-14)
        return float(sol.y[0, -1])


def tau_min(b: float, lipschitz: float, floor: float) -> float:
    """Zeno bound of spec 03 §3.6: ln(1 + L eps / b) / L, or eps / b when L = 0."""
    if lipschitz == 0:
        return floor / b
    return math.log1p(lipschitz * floor / b) / lipschitz
