"""What the two MPCs (`etcsim.cpf.mpc`, `etcsim.slap.mpc`) share: the RK4 of their transcriptions
and the verdict on an IPOPT solve.

Plain Python on purpose: `rk4` takes numpy arrays and CasADi symbols alike (style C7), so the
same arithmetic builds an OCP's shooting constraints and rolls out its initial guesses; this
module imports neither CasADi nor the engine, and any mechanism may use it.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

__all__ = ["IPOPT_ACCEPTED", "ipopt_succeeded", "rk4"]

IPOPT_ACCEPTED = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
"""IPOPT's ``return_status`` values whose point an MPC uses; anything else is a failed solve."""


def rk4(f: Callable[[Any, Any], Any], t, y, dt, substeps: int = 1):
    """Classical RK4 of y' = f(t, y) over [t, t + dt] in `substeps` equal steps h = dt / M.

    .. math::

        k_1 = f(t_s, y), \\; k_2 = f(t_s + h/2, y + h/2\\, k_1), \\;
        k_3 = f(t_s + h/2, y + h/2\\, k_2), \\; k_4 = f(t_s + h, y + h\\, k_3), \\;
        y \\leftarrow y + h/6\\, (k_1 + 2 k_2 + 2 k_3 + k_4),

    with t_s = t + s h for s = 0 .. M-1. Written once for both MPCs: the operations and their
    order are those each transcription used before it was shared, so their numbers are unchanged.

    Parameters
    ----------
    f : callable
        ``f(t, y)``, the rate; returns the kind and shape of `y`.
    t : float or casadi expression
        Start of the interval, s.
    y : ndarray or casadi column
        State at `t`.
    dt : float
        Interval length, s.
    substeps : int
        Number M of equal steps, >= 1.

    Returns
    -------
    ndarray or casadi column: the state at t + dt.
    """
    if substeps < 1:
        raise ValueError(f"`substeps` must be at least 1, found {substeps}")
    h = dt / substeps
    for s in range(substeps):
        tau = t + s * h
        k1 = f(tau, y)
        k2 = f(tau + h / 2, y + (h / 2) * k1)
        k3 = f(tau + h / 2, y + (h / 2) * k2)
        k4 = f(tau + h, y + h * k3)
        y = y + (h / 6) * (k1 + 2 * k2 + 2 * k3 + k4)
    return y


def ipopt_succeeded(stats: Mapping[str, Any]) -> bool:
    """Whether an IPOPT solve ended in a point the MPC may use (`IPOPT_ACCEPTED`).

    CasADi's own ``stats["success"]`` also counts IPOPT's Feasible_Point_Found, which IPOPT
    gives only to problems without degrees of freedom; neither MPC is one, so on them the two
    verdicts agree.

    Parameters
    ----------
    stats : mapping
        ``solver.stats()`` of a CasADi ``nlpsol`` after a solve.

    Returns
    -------
    bool
    """
    return stats.get("return_status") in IPOPT_ACCEPTED
