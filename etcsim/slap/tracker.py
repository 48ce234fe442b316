"""The tracker (spec 05 §2.1): a unicycle driven by accelerations, (5.1)-(5.5).

State ``z = [x, y, chi, v, r]`` (position in m, course angle chi in rad, speed v in m/s, course
rate r in rad/s) and input ``m = [a_v, a_r]`` (m/s^2, rad/s^2), held constant over a sample
(zero-order hold). The right-hand side is written once (style C7): `rhs` accepts numpy arrays
and CasADi symbols alike, and `rk4` built on it is both the OCP's discrete model g_d (5.4) and,
through `propagate`, the fine integration of the simulated truth (spec A2). With m held, v and r
change linearly within a sample, so box bounds that hold at the sample instants hold in between.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from etcsim import ocp
from etcsim.config import config, param

__all__ = ["TrackerLimits", "propagate", "rhs", "rk4"]


def _casadi(*values) -> bool:
    return any(isinstance(v, ca.SX | ca.MX | ca.DM) for v in values)


def rhs(z, m):
    """(5.1)-(5.3): dz/dt = [v cos chi, v sin chi, r, a_v, a_r].

    Parameters
    ----------
    z : ndarray, shape (5,) or (5, k), or casadi SX/MX/DM, shape (5, 1)
        Tracker state [x, y, chi, v, r] (k states column by column in numpy).
    m : ndarray, shape (2,) or (2, k), or casadi SX/MX/DM, shape (2, 1)
        Input [a_v, a_r], in m/s^2 and rad/s^2.

    Returns
    -------
    ndarray, shape (5,) or (5, k), or a casadi column of the kind of the inputs.
    """
    symbolic = _casadi(z, m)
    cos, sin = (ca.cos, ca.sin) if symbolic else (np.cos, np.sin)
    rates = (z[3] * cos(z[2]), z[3] * sin(z[2]), z[4], m[0], m[1])
    return ca.vertcat(*rates) if symbolic else np.array(rates, dtype=float)


def rk4(z, m, dt, substeps: int = 4):
    """g_d (5.4): classical RK4 (`etcsim.ocp.rk4`) over `dt` in `substeps` equal steps with m
    held (spec A2).

    Parameters
    ----------
    z : array_like, shape (5,), or casadi column, shape (5, 1)
        State at the start of the interval.
    m : array_like, shape (2,), or casadi column, shape (2, 1)
        Input held over the interval.
    dt : float
        Interval length T_s, in s.
    substeps : int
        Number M of equal RK4 steps (4 in the OCP).

    Returns
    -------
    ndarray, shape (5,), or casadi column: the state after `dt`.
    """
    if not _casadi(z, m):
        z, m = np.asarray(z, dtype=float), np.asarray(m, dtype=float)
    return ocp.rk4(lambda t, state: rhs(state, m), 0.0, z, dt, substeps)


def propagate(z, m, dt: float, max_step: float = 0.1) -> np.ndarray:
    """The truth (spec §2.1): RK4 of (5.1)-(5.3) over `dt` with m held, in steps <= `max_step`.

    Parameters
    ----------
    z : array_like, shape (5,)
        State at the start.
    m : array_like, shape (2,)
        Input held over the interval.
    dt : float
        Duration, in s (>= 0).
    max_step : float
        Largest RK4 step, in s; the interval is split into ceil(dt / max_step) equal steps.

    Returns
    -------
    ndarray, shape (5,)
    """
    if dt < 0:
        raise ValueError(f"`dt` must be non-negative, found {dt}")
    if max_step <= 0:
        raise ValueError(f"`max_step` must be positive, found {max_step}")
    if dt == 0:
        return np.array(z, dtype=float)
    # The relative slack keeps dt = 2, max_step = 0.1 at 20 steps despite rounding.
    steps = max(1, math.ceil(dt / max_step * (1 - 1e-12)))
    return rk4(z, m, dt, steps)


@config
class TrackerLimits:
    """The boxes (5.5) on the speeds and the accelerations of every tracker (Table 5.1)."""

    v_min: float = param(0.0, doc="lower bound on the speed v, in m/s", ge=0.0)
    v_max: float = param(4.0, doc="upper bound on the speed v, in m/s")
    r_min: float = param(-0.2, doc="lower bound on the course rate r, in rad/s")
    r_max: float = param(0.2, doc="upper bound on the course rate r, in rad/s")
    a_v_min: float = param(-0.1, doc="lower bound on the linear acceleration a_v, in m/s^2")
    a_v_max: float = param(0.1, doc="upper bound on the linear acceleration a_v, in m/s^2")
    a_r_min: float = param(-0.01, doc="lower bound on the angular acceleration a_r, in rad/s^2")
    a_r_max: float = param(0.01, doc="upper bound on the angular acceleration a_r, in rad/s^2")

    def check(self) -> list[tuple[str, str]]:
        """Every lower bound below its upper bound, v_min >= 0, and m = 0 strictly inside."""
        problems = []
        if self.v_min < 0:
            problems.append(("v_min", f"expected v_min >= 0, found {self.v_min}"))
        for name in ("v", "r", "a_v", "a_r"):
            lo, hi = getattr(self, f"{name}_min"), getattr(self, f"{name}_max")
            if not lo < hi:
                problems.append(
                    (f"{name}_max", f"expected {name}_max > {name}_min = {lo}, found {hi}")
                )
        for name in ("a_v", "a_r"):
            # A tracker that cannot both speed up and slow down (turn both ways) cannot follow.
            lo, hi = getattr(self, f"{name}_min"), getattr(self, f"{name}_max")
            if lo < hi and not lo < 0 < hi:
                problems.append(
                    (f"{name}_max", f"expected {name}_min < 0 < {name}_max, found [{lo}, {hi}]")
                )
        return problems
