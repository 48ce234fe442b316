"""Segment propagators: the local state between two discontinuities, as a dense-output object.

Two paths share one result type, `Segment` (style C3):

* `propagate_ode`: `scipy.integrate.solve_ivp` with one terminal event per exact trigger; roots
  are located by brentq on the step interpolant (to about 4 EPS), so an event time is as exact
  as the interpolant, which ``rtol``/``atol`` control.
* `LtiPropagator.propagate`: for affine time-invariant dynamics the solution is
  ``exp(M_a (t - t0)) [z0; 1]``, evaluated exactly from one eigendecomposition of the augmented
  matrix ``M_a`` (or `scipy.linalg.expm` when it is defective). The trigger functions are scanned
  on a grid of ``scan_step`` and the first sign change is refined by brentq on the exact
  solution, so no ODE solver runs at all.

  The refinement is lazy: the segment first reports only the bracket ``[lo, hi]`` of the first
  sign change (``needs_refine``), and the agent calls `Segment.refine` when it actually reaches
  ``lo``. Most plans are cut short by a message arrival, and their roots are never needed.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp
from scipy.linalg import expm
from scipy.optimize import brentq

from etcsim.engine.behaviour import LtiDynamics, Trigger

__all__ = ["LtiPropagator", "Segment", "propagate_ode"]

# Root tolerance of the LTI path, matching solve_ivp's event location (4 EPS in time).
_ROOT_XTOL = 4 * np.finfo(float).eps
# Above this eigenvector condition number the eigendecomposition is not trusted.
_MAX_EIGVEC_COND = 1e8


@dataclass(slots=True)
class Segment:
    """Local solution on ``[t0, t1]``: callable as ``seg(t)`` for scalar or array `t`.

    Attributes
    ----------
    t0, t1 : float
        Start and end of the segment; ``t1`` is the first trigger crossing if one was found.
    which : int or None
        Index of the exact trigger that crosses at ``t1``, or None when the segment simply ends.
    nfev, n_roots : int
        Right-hand side (or propagator) evaluations and located roots, for solver statistics.
    """

    t0: float
    t1: float
    which: int | None
    evaluate: Callable[[float | np.ndarray], np.ndarray]
    nfev: int = 0
    n_roots: int = 0
    bracket: tuple[float, float, list[Trigger], list[int]] | None = None

    def __call__(self, t: float | np.ndarray) -> np.ndarray:
        return self.evaluate(t)

    @property
    def needs_refine(self) -> bool:
        """A sign change is bracketed in ``[t1, bracket hi]`` but not yet located."""
        return self.bracket is not None

    def refine(self) -> None:
        """Locate the bracketed crossing by brentq on the exact solution; sets t1 and which."""
        lo, hi, triggers, indices = self.bracket
        self.bracket = None
        best = (hi, None)
        for trig, k in zip(triggers, indices, strict=True):
            root, info = brentq(
                lambda s, g=trig.g: float(g(s, self.evaluate(s))),
                lo,
                hi,
                xtol=_ROOT_XTOL,
                full_output=True,
            )
            self.nfev += info.function_calls
            self.n_roots += 1
            best = min(best, (root, k), key=lambda rk: rk[0])
        self.t1, self.which = float(best[0]), best[1]


def _constant(t0: float, z0: np.ndarray) -> Segment:
    z0 = z0.copy()

    def evaluate(t):
        return z0.copy() if np.ndim(t) == 0 else np.repeat(z0[:, None], np.size(t), axis=1)

    return Segment(t0, t0, None, evaluate)


def propagate_ode(
    fun: Callable[[float, np.ndarray], np.ndarray],
    t0: float,
    z0: np.ndarray,
    t_end: float,
    triggers: Sequence[Trigger],
    *,
    rtol: float,
    atol: float,
    method: str = "RK45",
) -> Segment:
    """Integrate ``dz/dt = fun(t, z)`` from `t0` to the first trigger crossing or `t_end`.

    Parameters
    ----------
    fun : callable
        Right-hand side, ``fun(t, z) -> ndarray, shape (n,)``.
    t0, t_end : float
        Segment start and planned end, in seconds.
    z0 : ndarray, shape (n,)
        State at `t0`.
    triggers : sequence of Trigger
        Exact triggers, located as terminal upward crossings.
    rtol, atol : float
        solve_ivp tolerances; they bound the error of the located event times.
    method : str
        solve_ivp method.
    """
    if t_end <= t0:
        return _constant(t0, z0)
    events = []
    for trig in triggers:

        def event(t, z, g=trig.g):
            return float(g(t, z))

        event.terminal = True
        event.direction = 1.0
        events.append(event)
    sol = solve_ivp(
        fun,
        (t0, t_end),
        z0,
        method=method,
        rtol=rtol,
        atol=atol,
        dense_output=True,
        events=events or None,
    )
    if sol.status == -1:
        raise RuntimeError(f"solve_ivp failed on [{t0}, {t_end}]: {sol.message}")
    which, t1 = None, t_end
    for k, hits in enumerate(sol.t_events or ()):
        if len(hits) and hits[0] < t1:
            which, t1 = k, float(hits[0])
    dense = sol.sol
    return Segment(t0, t1, which, dense, nfev=sol.nfev, n_roots=int(which is not None))


class LtiPropagator:
    """Exact propagation of dz/dt = M z + b with cached spectral data.

    Parameters
    ----------
    dynamics : LtiDynamics
        The segment's matrix ``M`` (n, n) and offset ``b`` (n,).
    scan_step : float
        Grid step, in seconds, on which trigger functions are scanned for a sign change before
        brentq refines it. A trigger that rises above zero and falls back within one step is
        missed, so choose it below the fastest time constant of the trigger function.
    """

    def __init__(self, dynamics: LtiDynamics, scan_step: float) -> None:
        m = np.asarray(dynamics.matrix, dtype=float)
        n = m.shape[0]
        self.n = n
        self.scan_step = scan_step
        aug = np.zeros((n + 1, n + 1))
        aug[:n, :n] = m
        aug[:n, n] = dynamics.offset
        self._aug = aug
        lam, vec = np.linalg.eig(aug)
        self._spectral = None
        if np.linalg.cond(vec) < _MAX_EIGVEC_COND:
            self._spectral = (lam, vec, np.linalg.inv(vec))

    def _evaluator(self, t0: float, z0: np.ndarray) -> Callable:
        """z(t) for scalar or array `t` from ``z(t0) = z0``."""
        za = np.append(z0, 1.0)
        n = self.n
        if self._spectral is not None:
            lam, vec, inv = self._spectral
            coeff = inv @ za

            def evaluate(t):
                if np.ndim(t) == 0:
                    return (vec @ (np.exp(lam * (t - t0)) * coeff)).real[:n]
                dt = np.asarray(t, dtype=float) - t0
                return (vec @ (np.exp(np.outer(lam, dt)) * coeff[:, None])).real[:n]

            return evaluate

        def evaluate(t):
            if np.ndim(t) == 0:
                return (expm(self._aug * (t - t0)) @ za)[:n]
            dt = np.asarray(t, dtype=float) - t0
            steps = np.diff(dt)
            if dt.size < 3 or not np.allclose(steps, steps[0], rtol=1e-9, atol=0.0):
                return (expm(self._aug[None] * dt[:, None, None]) @ za).T[:n]
            # A uniform grid (scans, output samples): one expm, then one matrix-vector
            # product per point instead of one expm per point.
            step = expm(self._aug * steps[0])
            out = np.empty((n + 1, dt.size))
            out[:, 0] = expm(self._aug * dt[0]) @ za
            for k in range(1, dt.size):
                out[:, k] = step @ out[:, k - 1]
            return out[:n]

        return evaluate

    def propagate(
        self, t0: float, z0: np.ndarray, t_end: float, triggers: Sequence[Trigger]
    ) -> Segment:
        """Exact solution from `t0` to the first bracketed trigger crossing or `t_end`."""
        if t_end <= t0:
            return _constant(t0, z0)
        evaluate = self._evaluator(t0, z0.copy())
        seg = Segment(t0, t_end, None, evaluate)
        if not triggers:
            return seg
        n_grid = max(2, math.ceil((t_end - t0) / self.scan_step) + 1)
        grid = np.linspace(t0, t_end, n_grid)
        states = evaluate(grid)
        seg.nfev = n_grid
        first, candidates = n_grid, []
        for k, trig in enumerate(triggers):
            values = np.asarray(trig.g(grid, states))
            # A trigger already >= 0 at t0 was handled by the agent's restart test.
            up = np.flatnonzero((values[:-1] < 0) & (values[1:] >= 0))
            if up.size and up[0] <= first:
                candidates = ([] if up[0] < first else candidates) + [(trig, k)]
                first = up[0]
        if candidates:
            seg.t1 = float(grid[first])
            seg.bracket = (
                seg.t1,
                float(grid[first + 1]),
                [c[0] for c in candidates],
                [c[1] for c in candidates],
            )
        return seg
