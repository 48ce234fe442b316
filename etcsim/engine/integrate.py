"""Segment propagators: the local state between two discontinuities, as a dense-output object.

Two paths share one result type, `Segment` (style C3), and one crossing search,
`etcsim.engine.crossing.CrossingScan`, which guarantees that no crossing of an exact trigger is
missed inside a step or a scan window (see that module for the guarantee and its tolerance):

* `propagate_ode`: steps a `scipy.integrate` solver (any ``solver.method``) and, on every step,
  samples each trigger function on the step interpolant at its ends and three interior points;
  the first crossing is located by brentq on the interpolant (to 4 EPS, as solve_ivp does), so
  an event time is as exact as the interpolant, which ``rtol``/``atol`` control.
* `LtiPropagator.propagate`: for affine time-invariant dynamics the solution is
  ``exp(M_a (t - t0)) [z0; 1]``, evaluated exactly from one eigendecomposition of the augmented
  matrix ``M_a`` (or `scipy.linalg.expm` when it is defective). The trigger functions are scanned
  on a grid of at most ``scan_step`` (four windows at least) and the suspect windows are resolved
  on the exact solution, so no ODE solver runs at all.

  The resolution is lazy: the segment first ends at the start of the earliest suspect window
  (``needs_refine``), and the agent calls `Segment.refine` when it actually reaches it. Most plans
  are cut short by a message arrival, and their roots are never needed.

Both paths keep the check points where a trigger rose above zero, and
`Segment.violations_before` reports those where it exceeded ``invariant_tol`` times its
threshold without firing (`Violation`) on the span the agent actually lived through.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import expm

from etcsim.engine.behaviour import LtiDynamics, Trigger
from etcsim.engine.crossing import CrossingScan, Violation, suspect_windows, violations
from etcsim.errors import SolverError

__all__ = ["LtiPropagator", "Segment", "propagate_ode"]

# Above this eigenvector condition number the eigendecomposition is not trusted.
_MAX_EIGVEC_COND = 1e8
# Check points of an ODE step, as fractions of the step: with both ends, five samples determine
# the quartic interpolant of RK45 and give three second differences.
_CHECKS = np.array([0.0, 0.25, 0.5, 0.75, 1.0])
# Fewest windows of an LTI scan, so that every window has a sampled second difference.
_MIN_WINDOWS = 4
# NOTE: RK23/RK45 (interpolant orders 2 and 3) interpolate as y_old + h Q p(x), p the powers
# x, x^2, .. of x = (t - t_old)/h.
# At the fixed check fractions p is a constant matrix: one product per step instead of the
# interpolant's own set-up, which costs as much as the rest of the per-step check.
_CHECK_POWERS = {
    order: np.cumprod(np.tile(_CHECKS[1:], (order + 1, 1)), axis=0) for order in (2, 3)
}


@dataclass(slots=True)
class Segment:
    """Local solution on ``[t0, t1]``: callable as ``seg(t)`` for scalar or array `t`.

    Attributes
    ----------
    t0, t1 : float
        Start and end of the segment; ``t1`` is the first trigger crossing if one was found, or
        the start of the next suspect window while ``needs_refine``.
    which : int or None
        Index of the exact trigger that crosses at ``t1``, or None when the segment simply ends.
    nfev, n_roots, n_maxima : int
        Right-hand side (or propagator) evaluations, located roots and window maximisations,
        for solver statistics.
    checks : list of (ndarray, ndarray)
        Check points ``(times, values)`` of the stretches that can hold a violation, for
        `violations_before`. Samples before the first suspect window are negative by
        construction (a non-negative one ends a quiet run, `suspect_windows`), so only a
        stretch that starts with a trigger already ``>= 0`` can: one that the agent's restart
        test did not fire.
    """

    t0: float
    t1: float
    which: int | None
    evaluate: Callable[[float | np.ndarray], np.ndarray]
    triggers: Sequence[Trigger] = ()
    nfev: int = 0
    n_roots: int = 0
    n_maxima: int = 0
    checks: list[tuple[np.ndarray, np.ndarray]] = field(default_factory=list)
    scan: CrossingScan | None = None
    t_plan: float = math.nan

    def __call__(self, t: float | np.ndarray) -> np.ndarray:
        return self.evaluate(t)

    @property
    def needs_refine(self) -> bool:
        """A suspect window starts at ``t1`` and is not resolved yet."""
        return self.scan is not None

    def violations_before(self, t: float, invariant_tol: float) -> list[Violation]:
        """Check points before `t` and before the crossing where the invariant was broken."""
        until = min(t, self.t1)
        found = []
        for times, values in self.checks:
            found += violations(self.triggers, times, values, invariant_tol, until)
        return found

    def refine(self) -> None:
        """Resolve the suspect window at ``t1``: the crossing, or the next window, or the end."""
        scan = self.scan
        nfev, n_roots, n_maxima = scan.nfev, scan.n_roots, scan.n_maxima
        found = scan.resolve_next()
        self.nfev += scan.nfev - nfev
        self.n_roots += scan.n_roots - n_roots
        self.n_maxima += scan.n_maxima - n_maxima
        if found is not None:
            (self.t1, self.which), self.scan = found, None
        elif scan.next_start is not None:
            self.t1 = scan.next_start
        else:
            self.t1, self.scan = self.t_plan, None


def _constant(t0: float, z0: np.ndarray) -> Segment:
    z0 = z0.copy()

    def evaluate(t):
        return z0.copy() if np.ndim(t) == 0 else np.repeat(z0[:, None], np.size(t), axis=1)

    return Segment(t0, t0, None, evaluate)


def _at_checks(dense, times: np.ndarray, rk: bool) -> np.ndarray:
    """The step interpolant at the check points ``times`` (the step's last four); `rk` for an
    RK23/RK45 interpolant."""
    if rk:
        return dense.y_old[:, None] + dense.h * (dense.Q @ _CHECK_POWERS[dense.order])
    return dense(times)


def _trigger_values(triggers: Sequence[Trigger], t: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Every trigger function at the instants `t` (k,): shape (len(triggers), k)."""
    if len(triggers) == 1:
        return np.asarray(triggers[0].g(t, z), dtype=float)[None]
    return np.array([trig.g(t, z) for trig in triggers], dtype=float)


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
    max_step: float = math.inf,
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
        Exact triggers, located as upward crossings of zero.
    rtol, atol : float
        Solver tolerances; they bound the error of the located event times.
    method : str
        A `scipy.integrate` solver: RK45, RK23, DOP853, Radau, BDF or LSODA.
    max_step : float
        Longest solver step, in seconds.
    """
    if t_end <= t0:
        return _constant(t0, z0)
    # A non-finite right-hand side is reported as a SolverError below, not as floating-point
    # warnings on stderr (one line per error, style C8).
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        return _propagate_ode(fun, t0, z0, t_end, triggers, rtol, atol, method, max_step)


class _FiniteCheck:
    """The right-hand side, noting the first instant where it is not finite.

    Radau, BDF and LSODA do not stop on a NaN or infinite derivative (LSODA steps on for ever,
    Radau and BDF fail in a factorisation), so their right-hand side goes through this.
    """

    __slots__ = ("fun", "t_bad")

    def __init__(self, fun: Callable[[float, np.ndarray], np.ndarray]) -> None:
        self.fun, self.t_bad = fun, None

    def __call__(self, t: float, z: np.ndarray) -> np.ndarray:
        dz = self.fun(t, z)
        if self.t_bad is None and not np.isfinite(dz).all():
            self.t_bad = float(t)
        return dz


# NOTE: explicit Runge-Kutta methods keep f at the current point (solver.f): a non-finite one
# at the start makes their initial step NaN, and their step loop never ends; later they shrink
# the step on a non-finite stage and fail by themselves. So they need one check at the start
# and none per evaluation.
_EXPLICIT = ("RK45", "RK23", "DOP853")
_NON_FINITE = "non-finite right-hand side"


def _propagate_ode(fun, t0, z0, t_end, triggers, rtol, atol, method, max_step) -> Segment:
    # scipy.integrate loads with the first scipy-stepped segment (imports only where used).
    from scipy import integrate

    rk = method in ("RK45", "RK23")
    check = None if method in _EXPLICIT else _FiniteCheck(fun)
    try:
        solver = getattr(integrate, method)(
            check or fun, t0, z0, t_end, rtol=rtol, atol=atol, max_step=max_step
        )
    except ValueError:
        if check is None or check.t_bad is None:
            raise
        raise SolverError(check.t_bad, method, _NON_FINITE) from None
    if check is None and not np.isfinite(solver.f).all():
        raise SolverError(t0, method, _NON_FINITE)
    times, interpolants = [t0], []
    seg = Segment(t0, t_end, None, None, triggers)
    if triggers:
        samples = np.empty((len(triggers), _CHECKS.size))
        samples[:, -1] = _trigger_values(triggers, np.array([t0]), z0[:, None])[:, 0]
    while solver.status == "running":
        try:
            message = solver.step()
        except ValueError:
            if check is None or check.t_bad is None:
                raise
            message = None
        if check is not None and check.t_bad is not None:
            raise SolverError(check.t_bad, method, _NON_FINITE)
        if solver.status == "failed":
            raise SolverError(solver.t, method, _failure(fun, solver, message))
        dense = solver.dense_output()
        interpolants.append(dense)
        if not triggers:
            times.append(solver.t)
            continue
        t_old, t_new = solver.t_old, solver.t
        step = t_old + (t_new - t_old) * _CHECKS
        step[-1] = t_new
        samples[:, 0] = samples[:, -1]
        samples[:, 1:] = _trigger_values(triggers, step[1:], _at_checks(dense, step[1:], rk))
        if samples[:, 0].max() >= 0.0:
            seg.checks.append((step, samples.copy()))
        windows = suspect_windows(samples)
        found = None
        if windows:
            scan = CrossingScan(triggers, step, windows, samples, dense)
            found = scan.first_crossing()
            seg.nfev += scan.nfev
            seg.n_roots += scan.n_roots
            seg.n_maxima += scan.n_maxima
        if found is not None:
            (seg.t1, seg.which) = found
            times.append(seg.t1)
            break
        times.append(t_new)
    seg.evaluate = integrate.OdeSolution(times, interpolants)
    seg.nfev += solver.nfev
    return seg


def _failure(fun, solver, message: str | None) -> str:
    """Why `solver` failed: a non-finite derivative where it stopped, or its own message with
    the size of the state (a state escaping to infinity shrinks the step to nothing)."""
    if not np.isfinite(fun(solver.t, solver.y)).all():
        return _NON_FINITE
    reason = (message or "step failed").rstrip(".").lower()
    return f"{reason} (largest |z| = {np.abs(solver.y).max():.3g})"


class LtiPropagator:
    """Exact propagation of dz/dt = M z + b with cached spectral data.

    Parameters
    ----------
    dynamics : LtiDynamics
        The segment's matrix ``M`` (n, n) and offset ``b`` (n,).
    scan_step : float
        Longest window, in seconds, of the grid on which trigger functions are scanned; a
        segment has four windows at least. The guarantee of `etcsim.engine.crossing` holds
        where ``g''`` is resolved by the grid, so keep it below the fastest time constant of
        the trigger function.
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
        n = self.n
        za = np.empty(n + 1)
        za[:n], za[n] = z0, 1.0
        if self._spectral is not None:
            lam, vec, inv = self._spectral
            coeff = inv @ za

            def evaluate(t):
                if type(t) is float or np.ndim(t) == 0:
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
        """Exact solution from `t0` to the earliest suspect window, or `t_end` if there is none."""
        if t_end <= t0:
            return _constant(t0, z0)
        evaluate = self._evaluator(t0, z0.copy())
        seg = Segment(t0, t_end, None, evaluate, triggers, t_plan=t_end)
        if not triggers:
            return seg
        n_grid = max(_MIN_WINDOWS, math.ceil((t_end - t0) / self.scan_step)) + 1
        grid = t0 + np.arange(n_grid) * ((t_end - t0) / (n_grid - 1))
        grid[-1] = t_end
        values = _trigger_values(triggers, grid, evaluate(grid))
        seg.nfev = n_grid
        if values[:, 0].max() >= 0.0:
            seg.checks.append((grid, values))
        windows = suspect_windows(values)
        if windows:
            seg.scan = CrossingScan(triggers, grid, windows, values, evaluate)
            seg.t1 = seg.scan.next_start
        return seg
