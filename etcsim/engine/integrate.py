"""Segment propagators: the local state between two discontinuities, as a dense-output object.

One contract, `Propagator`, has the shape of scipy's ``OdeSolver``: the public `propagate` keeps
the books and calls one private hook, ``_propagate_impl``. Three propagators implement it and
share one result type, `Segment` (style C3), one sampler of solver steps, `sample_steps`, and one
crossing check, `Segment.check_steps`, which runs `etcsim.engine.crossing.CrossingScan` (no
crossing of an exact trigger is missed inside a step or a scan window; see that module for the
guarantee and its tolerance) and counts its cost into the segment's `SolverStats`:

* `OdePropagator`: steps a `scipy.integrate` solver (any ``solver.method``) and samples each
  trigger function on every step's interpolant at its ends and three interior points (`CHECKS`);
  the first crossing is located by brentq on the interpolant (to 4 EPS, as solve_ivp does), so
  an event time is as exact as the interpolant, which ``rtol``/``atol`` control.
* `etcsim.engine.compiled.CompiledPropagator`: the same RK45 steps taken in compiled code, in
  chunks of steps sampled at once.
* `LtiPropagator`: for affine time-invariant dynamics the solution is
  ``exp(M_a (t - t0)) [z0; 1]``, evaluated exactly from one eigendecomposition of the augmented
  matrix ``M_a`` (or `scipy.linalg.expm` when it is defective). The trigger functions are scanned
  on a grid of at most ``scan_step`` (four windows at least) and the suspect windows are resolved
  on the exact solution, so no ODE solver runs at all.

  The resolution is lazy: the segment first ends at the start of the earliest suspect window
  (``needs_refine``), and the agent calls `Segment.refine` when it actually reaches it. Most plans
  are cut short by a message arrival, and their roots are never needed.

An agent holds one `SwitchedPropagator`, chosen once from its behaviour and the settings
(`etcsim.engine.agent.propagator_for`): exact LTI while the behaviour's ``lti()`` gives dynamics,
else its nonlinear propagator, compiled or scipy-stepped.

Every propagator keeps the check points where a trigger rose above zero, and
`Segment.violations_before` reports those where it exceeded ``invariant_tol`` times its
threshold without firing (`Violation`) on the span the agent actually lived through.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import expm

from etcsim.engine.behaviour import LtiDynamics, Trigger
from etcsim.engine.crossing import (
    CrossingScan,
    SolverStats,
    Violation,
    clearly_quiet_stretches,
    suspect_windows,
    violations,
)
from etcsim.errors import SolverError

__all__ = [
    "CHECKS",
    "LtiPropagator",
    "OdePropagator",
    "Propagator",
    "Segment",
    "SolverStats",
    "SwitchedPropagator",
    "propagate_ode",
    "sample_steps",
    "trigger_values",
]

# Above this eigenvector condition number the eigendecomposition is not trusted.
_MAX_EIGVEC_COND = 1e8
CHECKS = np.array([0.0, 0.25, 0.5, 0.75, 1.0])
"""Check points of a solver step, as fractions of the step: with both ends, five samples
determine the quartic interpolant of RK45 and give three second differences."""
# Fewest windows of an LTI scan, so that every window has a sampled second difference.
_MIN_WINDOWS = 4
# NOTE: RK23/RK45 (interpolant orders 2 and 3) interpolate as y_old + h Q p(x), p the powers
# x, x^2, .. of x = (t - t_old)/h.
# At the fixed check fractions p is a constant matrix: one product per step instead of the
# interpolant's own set-up, which costs as much as the rest of the per-step check.
CHECK_POWERS = {order: np.cumprod(np.tile(CHECKS[1:], (order + 1, 1)), axis=0) for order in (2, 3)}
"""The powers ``x, x^2, ..`` of the interior and end `CHECKS`, by interpolant order."""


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
    stats : SolverStats
        What the segment cost, the refinements included.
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
    evaluate: Callable[[float | np.ndarray], np.ndarray] | None
    triggers: Sequence[Trigger] = ()
    stats: SolverStats = field(default_factory=SolverStats)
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

    def check_steps(
        self,
        times: np.ndarray,
        samples: np.ndarray,
        solution: Callable[[int], Callable[[float], np.ndarray]],
        *,
        lazy: bool = False,
    ) -> int | None:
        """Check sampled stretches of the segment for the first crossing (`Propagator` rule 3).

        Notes the check points of every stretch that starts with a trigger ``>= 0``, finds the
        suspect windows (`suspect_windows`) and resolves them in time order up to the first
        crossing, which ends the segment (``t1``, ``which``); the work goes into ``stats``.

        Parameters
        ----------
        times : ndarray, shape (s, K + 1)
            Sample instants of s consecutive stretches (solver steps, or one scan grid).
        samples : ndarray, shape (m, s, K + 1)
            The m triggers at `times`.
        solution : callable
            ``solution(k)`` is the state ``z(t)`` on stretch k, for the crossing search.
        lazy : bool
            Leave the suspect windows pending: the segment ends at the first one
            (``needs_refine``) and `refine` resolves them when the agent reaches it.

        Returns
        -------
        int or None
            The stretch where the segment now ends, or None.
        """
        if times.shape[0] == 1:
            candidates, starts_high = (0,), (samples[:, 0, 0].max() >= 0.0,)
        else:
            starts_high = samples[:, :, 0].max(axis=0) >= 0.0
            # NOTE: rule 1 of `etcsim.engine.crossing` on every stretch at once in array
            # operations; only those it does not clear, or that start with a trigger >= 0, go on.
            candidates = np.flatnonzero(~clearly_quiet_stretches(samples) | starts_high)
        for k in candidates:
            values = samples[:, k]
            if starts_high[k]:
                self.checks.append((times[k], values))
            windows = suspect_windows(values)
            if not windows:
                continue
            scan = CrossingScan(self.triggers, times[k], windows, values, solution(k))
            if lazy:
                self.scan, self.t1 = scan, scan.next_start
                return int(k)
            found = scan.first_crossing(self.stats)
            if found is not None:
                self.t1, self.which = found
                return int(k)
        return None

    def refine(self) -> SolverStats:
        """Resolve the suspect window at ``t1``: the crossing, or the next window, or the end.

        Returns what it cost, already added to ``stats``.
        """
        scan, spent = self.scan, SolverStats()
        found = scan.resolve_next(spent)
        self.stats += spent
        if found is not None:
            (self.t1, self.which), self.scan = found, None
        elif scan.next_start is not None:
            self.t1 = scan.next_start
        else:
            self.t1, self.scan = self.t_plan, None
        return spent


def _constant(t0: float, z0: np.ndarray) -> Segment:
    z0 = z0.copy()

    def evaluate(t):
        return z0.copy() if np.ndim(t) == 0 else np.repeat(z0[:, None], np.size(t), axis=1)

    return Segment(t0, t0, None, evaluate)


def trigger_values(triggers: Sequence[Trigger], t: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Every trigger function at the instants `t` (k,): shape (len(triggers), k)."""
    if len(triggers) == 1:
        return np.asarray(triggers[0].g(t, z), dtype=float)[None]
    return np.array([trig.g(t, z) for trig in triggers], dtype=float)


def sample_steps(
    triggers: Sequence[Trigger],
    t_old: float | np.ndarray,
    t_new: float | np.ndarray,
    g_start: np.ndarray,
    states: Callable[[np.ndarray], np.ndarray],
) -> tuple[np.ndarray, np.ndarray]:
    """Every trigger at the `CHECKS` of consecutive solver steps, for `Segment.check_steps`.

    Parameters
    ----------
    triggers : sequence of Trigger
        The m exact triggers.
    t_old, t_new : float or ndarray, shape (s, 1)
        Start and end of each of s consecutive steps, in seconds; floats for one step.
    g_start : ndarray, shape (m,)
        The triggers at the start of the first step.
    states : callable
        ``states(t)``: the state at the instants ``t`` (4 s,), each step's interior and end
        check points in step order, shape (n, 4 s).

    Returns
    -------
    times : ndarray, shape (s, 5)
        The check instants.
    samples : ndarray, shape (m, s, 5)
        The triggers there; a step's first sample is the previous step's last.
    """
    # NOTE: floats for the one step of the scipy path, which samples every step: scalar
    # arithmetic there saves a third of the numpy calls of this function.
    times = np.atleast_2d(t_old + (t_new - t_old) * CHECKS)
    times[:, -1:] = t_new
    inner = times[:, 1:].reshape(-1)
    m, s = len(triggers), times.shape[0]
    samples = np.empty((m, s, CHECKS.size))
    samples[:, :, 1:] = trigger_values(triggers, inner, states(inner)).reshape(m, s, -1)
    samples[:, 0, 0] = g_start
    if s > 1:
        samples[:, 1:, 0] = samples[:, :-1, -1]
    return times, samples


class Propagator(ABC):
    """Propagates the local state over one segment, to the first crossing of exact triggers.

    The shape of scipy's ``OdeSolver``: `propagate` keeps the books and calls one hook,
    ``_propagate_impl(seg, z0)``, which follows these rules:

    1. It is called only for ``seg.t1 > seg.t0``, with ``seg.t1`` the planned end, ``seg.t_plan``
       the same, ``seg.which`` None and ``seg.triggers`` the exact triggers.
    2. It sets ``seg.evaluate``, the dense solution on ``[seg.t0, seg.t1]`` for the final
       ``t1``.
    3. It samples the triggers on its steps (`sample_steps`) or its scan grid and hands them to
       `Segment.check_steps`, which alone notes check points, runs the crossing search, counts
       its cost and ends the segment at the first crossing; it takes no step beyond that one.
    4. It adds its own evaluations of the right-hand side or of the solution to
       ``seg.stats.nfev``.
    5. A failure of the solver is a `SolverError` naming the instant and the method.
    """

    def propagate(
        self, t0: float, z0: np.ndarray, t_stop: float, triggers: Sequence[Trigger]
    ) -> Segment:
        """The segment from ``z(t0) = z0`` to the first crossing of `triggers` or `t_stop`.

        Parameters
        ----------
        t0 : float
            Segment start, in seconds.
        z0 : ndarray, shape (n,)
            State at `t0`.
        t_stop : float
            Planned end, in seconds; ``t_stop <= t0`` gives a constant segment of no length.
        triggers : sequence of Trigger
            Exact triggers, located as upward crossings of zero.
        """
        if t_stop <= t0:
            seg = _constant(t0, z0)
        else:
            seg = Segment(t0, t_stop, None, None, triggers, t_plan=t_stop)
            self._propagate_impl(seg, z0)
        seg.stats.segments = 1
        return seg

    @abstractmethod
    def _propagate_impl(self, seg: Segment, z0: np.ndarray) -> None:
        """Fill `seg` from ``z(seg.t0) = z0`` (the rules of the class docstring)."""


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
_LOOSE_DENSE = ("DOP853",)
"""Methods whose states at single instants are re-integrated (`_ReintegratedStep`)."""
_NON_FINITE = "non-finite right-hand side"


class OdePropagator(Propagator):
    """Segments of ``dz/dt = fun(t, z)`` stepped by a `scipy.integrate` solver.

    Parameters
    ----------
    fun : callable
        Right-hand side, ``fun(t, z) -> ndarray, shape (n,)``.
    method : str
        A `scipy.integrate` solver: RK45, RK23, DOP853, Radau, BDF or LSODA.
    rtol, atol : float
        Solver tolerances; they bound the error of the located event times.
    max_step : float
        Longest solver step, in seconds.
    """

    def __init__(
        self,
        fun: Callable[[float, np.ndarray], np.ndarray],
        *,
        method: str = "RK45",
        rtol: float,
        atol: float,
        max_step: float = math.inf,
    ) -> None:
        self.fun, self.method = fun, method
        self.rtol, self.atol, self.max_step = rtol, atol, max_step
        self._work = _LsodaWork()

    def _propagate_impl(self, seg: Segment, z0: np.ndarray) -> None:
        # A non-finite right-hand side is reported as a SolverError, not as floating-point
        # warnings on stderr (one line per error, style C8).
        with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
            self._step(seg, z0)

    def _step(self, seg: Segment, z0: np.ndarray) -> None:
        # scipy.integrate loads with the first scipy-stepped segment (imports only where used).
        from scipy import integrate

        fun, method, t0, triggers = self.fun, self.method, seg.t0, seg.triggers
        check = None if method in _EXPLICIT else _FiniteCheck(fun)
        try:
            solver = getattr(integrate, method)(
                check or fun, t0, z0, seg.t1, rtol=self.rtol, atol=self.atol, max_step=self.max_step
            )
        except ValueError:
            if check is None or check.t_bad is None:
                raise
            raise SolverError(check.t_bad, method, _NON_FINITE) from None
        self._work.adopt(solver)
        if check is None and not np.isfinite(solver.f).all():
            raise SolverError(t0, method, _NON_FINITE)
        rk = method in ("RK45", "RK23")
        loose = method in _LOOSE_DENSE
        times, interpolants = [t0], []
        if triggers:
            g_end = trigger_values(triggers, np.array([t0]), z0[:, None])[:, 0]
        while solver.status == "running":
            if loose:
                t_old, y_old = solver.t, solver.y.copy()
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
            if loose:
                dense = _ReintegratedStep(dense, self, t_old, y_old, solver.t, solver.y, seg.stats)
            interpolants.append(dense)
            if not triggers:
                times.append(solver.t)
                continue
            step, samples = sample_steps(
                triggers, solver.t_old, solver.t, g_end, lambda t, d=dense: _at_checks(d, t, rk)
            )
            if seg.check_steps(step, samples, lambda _, d=dense: d) is not None:
                times.append(seg.t1)
                break
            g_end = samples[:, 0, -1]
            times.append(solver.t)
        seg.evaluate = integrate.OdeSolution(times, interpolants)
        seg.stats.nfev += solver.nfev
        self._work.give_back(solver)


class _ReintegratedStep:
    """One step of a method whose dense output rtol does not control (`_LOOSE_DENSE`): the
    state at a single instant integrated afresh from the step's start, at the segment's
    tolerances; many instants at once (the trigger samples, the output grid) from the
    interpolant.

    NOTE: scipy's DOP853 interpolant was off by up to 3e-5 mid-step on the stability-limited
    steps of the six-agent loop (h lambda near 5.6) while its step ends held 3e-9, and every
    root and every restart takes its state at one instant. Re-integrated there, the first
    event times are as close to a tight reference as RK45's.
    """

    def __init__(self, dense, propagator, t_old, y_old, t_new, y_new, stats) -> None:
        self.dense, self.propagator, self.stats = dense, propagator, stats
        self.t_old, self.y_old, self.t_new, self.y_new = t_old, y_old, t_new, y_new.copy()

    def __call__(self, t):
        if np.ndim(t):
            return self.dense(t)
        t = float(t)
        if t == self.t_new:
            return self.y_new.copy()
        if t <= self.t_old:
            return self.y_old.copy()
        from scipy import integrate

        p = self.propagator
        step = getattr(integrate, p.method)(
            p.fun, self.t_old, self.y_old, t, rtol=p.rtol, atol=p.atol, max_step=p.max_step,
            first_step=t - self.t_old,
        )  # fmt: skip
        while step.status == "running":
            step.step()
        self.stats.nfev += step.nfev
        return step.y if step.status == "finished" else self.dense(t)


class _LsodaWork:
    """The work arrays of finished LSODA solvers, handed on to new ones.

    NOTE: scipy 1.17's C LSODA keeps one reference to ``rwork`` and ``iwork`` per step, so the
    arrays of every solver outlive it: two per segment, most of the memory of a long run of
    short segments (20 MB in 1500 s of ``dec_2d_3``), and still 110 bytes of array headers
    per segment with their buffers freed. A new solver takes the arrays of a finished one of
    the same sizes, its own initial work values copied in before its first step, so the
    stray references pile up on one pair of arrays per size. Solvers of other methods pass.
    """

    def __init__(self) -> None:
        self._free: dict[tuple[int, int], list[tuple[np.ndarray, np.ndarray]]] = {}

    @staticmethod
    def _integrator(solver):
        return getattr(getattr(solver, "_lsoda_solver", None), "_integrator", None)

    def adopt(self, solver) -> None:
        """Give the new `solver` (no step taken yet) a finished solver's arrays."""
        integrator = self._integrator(solver)
        if integrator is None:
            return
        args = integrator.call_args
        if args[4] is not integrator.rwork or args[5] is not integrator.iwork:
            return  # not the layout of scipy's lsoda wrapper this was written against
        free = self._free.get((integrator.rwork.size, integrator.iwork.size))
        if free:
            rwork, iwork = free.pop()
            rwork[:], iwork[:] = integrator.rwork, integrator.iwork
            integrator.rwork, integrator.iwork = rwork, iwork
            args[4], args[5] = rwork, iwork

    def give_back(self, solver) -> None:
        """Take the arrays of the finished `solver` (its dense outputs hold copies)."""
        integrator = self._integrator(solver)
        if integrator is not None:
            key = (integrator.rwork.size, integrator.iwork.size)
            self._free.setdefault(key, []).append((integrator.rwork, integrator.iwork))


def _at_checks(dense, times: np.ndarray, rk: bool) -> np.ndarray:
    """The step interpolant at the check points ``times`` (the step's last four); `rk` for an
    RK23/RK45 interpolant."""
    if rk:
        return dense.y_old[:, None] + dense.h * (dense.Q @ CHECK_POWERS[dense.order])
    return dense(times)


def _failure(fun, solver, message: str | None) -> str:
    """Why `solver` failed: a non-finite derivative where it stopped, or its own message with
    the size of the state (a state escaping to infinity shrinks the step to nothing)."""
    if not np.isfinite(fun(solver.t, solver.y)).all():
        return _NON_FINITE
    reason = (message or "step failed").rstrip(".").lower()
    return f"{reason} (largest |z| = {np.abs(solver.y).max():.3g})"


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
    """One segment of ``dz/dt = fun(t, z)`` from a fresh `OdePropagator` (its parameters and
    those of `Propagator.propagate`), for scripts and tests that need no agent."""
    propagator = OdePropagator(fun, method=method, rtol=rtol, atol=atol, max_step=max_step)
    return propagator.propagate(t0, z0, t_end, triggers)


class LtiPropagator(Propagator):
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

    def _propagate_impl(self, seg: Segment, z0: np.ndarray) -> None:
        """The exact solution, the segment ending at the earliest suspect window if any."""
        t0, t_end, triggers = seg.t0, seg.t1, seg.triggers
        seg.evaluate = evaluate = self._evaluator(t0, z0.copy())
        if not triggers:
            return
        n_grid = max(_MIN_WINDOWS, math.ceil((t_end - t0) / self.scan_step)) + 1
        grid = t0 + np.arange(n_grid) * ((t_end - t0) / (n_grid - 1))
        grid[-1] = t_end
        values = trigger_values(triggers, grid, evaluate(grid))
        seg.stats.nfev += n_grid
        seg.check_steps(grid[None], values[:, None], lambda _: evaluate, lazy=True)


class SwitchedPropagator(Propagator):
    """A behaviour's segments: exact while ``lti()`` gives dynamics, else `nonlinear`.

    Behaviour rule 2 lets ``lti()`` change at any discontinuity (a cpf vehicle switches with
    its nominal speed), so each segment asks it; the `LtiPropagator` of the current dynamics
    is kept while the behaviour returns the same object.

    Parameters
    ----------
    lti : callable
        The behaviour's ``lti()``.
    scan_step : float
        The scan step of the exact segments (`LtiPropagator`).
    nonlinear : Propagator
        The propagator of the other segments.
    """

    def __init__(
        self,
        lti: Callable[[], LtiDynamics | None],
        scan_step: float,
        nonlinear: Propagator,
    ) -> None:
        self.lti, self.scan_step, self.nonlinear = lti, scan_step, nonlinear
        self._dynamics: LtiDynamics | None = None
        self._exact: LtiPropagator | None = None

    def _propagate_impl(self, seg: Segment, z0: np.ndarray) -> None:
        # The books are kept once, by this propagator's `propagate`.
        dynamics = self.lti()
        if dynamics is None:
            self.nonlinear._propagate_impl(seg, z0)
            return
        if dynamics is not self._dynamics:
            finite = np.isfinite(dynamics.matrix).all() and np.isfinite(dynamics.offset).all()
            if not (finite and np.isfinite(z0).all()):
                # A state that diverged (a gain far beyond stability, say) reaches the linear
                # dynamics: one line, not numpy's eigen-decomposition error.
                raise SolverError(seg.t0, "exact LTI", "non-finite state or linear dynamics")
            self._dynamics, self._exact = dynamics, LtiPropagator(dynamics, self.scan_step)
        self._exact._propagate_impl(seg, z0)
