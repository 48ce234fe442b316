"""Nonlinear segments stepped in compiled code: Dormand-Prince RK45 on a numba right-hand side.

`dormand_prince` takes the steps of `scipy.integrate.RK45` (the same initial-step rule, step
control with safety 0.9 and factors 0.2 and 10, no growth after a rejection, RMS error norm,
quartic dense output) in numba-compiled code on a numba right-hand side, so a step costs a few
microseconds instead of scipy's ~40 us of Python and small-array numpy calls. It returns a run
of steps as arrays, and the solver's state after them, from which a later call continues exactly;
triggers are not evaluated inside.

`CompiledPropagator` steps a segment in chunks (16 steps, doubling up to 4096) and checks each
chunk's steps at once, with the sampler and the crossing check of every propagator
(`etcsim.engine.integrate.sample_steps`, `Segment.check_steps`): each step's interpolant at the
five check points (both ends and three interior points), every trigger on all of them in one
vectorised call, and the rule-1 bound of `etcsim.engine.crossing` in array operations; only the
steps that bound does not clear go through `suspect_windows` and `CrossingScan`, in time order,
up to the first crossing. The guarantee of `etcsim.engine.crossing` holds as on the scipy path
(the same samples per step and the same rule). Steps of the chunk after the first crossing are
discarded: at a few microseconds each, cheaper than a Python call per step.

The arithmetic is scipy's algorithm, not its bits: stages and norms are summed in compiled loops
and the model's functions come from the compiled libm, so states differ from scipy's in the last
bits and event times by far less than ``rtol`` (tests/engine/test_compiled.py compares them).

A model's right-hand side has the signature `RHS_SIGNATURE`, ``rhs(t, z, params, dz)`` writing
dz/dt into ``dz``, all parameters in one float array. `dormand_prince` takes it as a first-class
function of that type (a function pointer), so it is compiled once for every model, and both are
cached on disk (numba ``cache=True``): the first run on a machine compiles (about 10 s), later
processes load the machine code (a fraction of a second, with numba's import).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numba import njit, types

from etcsim.engine.behaviour import CompiledDerivative
from etcsim.engine.integrate import (
    CHECK_POWERS,
    Propagator,
    Segment,
    sample_steps,
    trigger_values,
)
from etcsim.errors import SolverError
from etcsim.interrupts import call_interruptibly

__all__ = ["RHS_SIGNATURE", "CompiledPropagator", "DenseSteps", "dormand_prince"]

_VECTOR, _MATRIX, _TENSOR = types.float64[::1], types.float64[:, ::1], types.float64[:, :, ::1]
RHS_SIGNATURE = types.void(types.float64, _VECTOR, _VECTOR, _VECTOR)
"""``rhs(t, z, params, dz)``: dz/dt at ``(t, z)`` into ``dz``; compile with
``njit(RHS_SIGNATURE, cache=True)``."""
_RHS = types.FunctionType(RHS_SIGNATURE)

# The Dormand-Prince 5(4) pair (Dormand and Prince 1980) with Shampine's quartic dense output
# (1986, optimum c_6), as scipy.integrate.RK45 tabulates it (frozen into the compiled code).
_C = np.array([0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1])
_A = np.array(
    [
        [0, 0, 0, 0, 0],
        [1 / 5, 0, 0, 0, 0],
        [3 / 40, 9 / 40, 0, 0, 0],
        [44 / 45, -56 / 15, 32 / 9, 0, 0],
        [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0],
        [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656],
    ]
)
_B = np.array([35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84])
_E = np.array([-71 / 57600, 0, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40])
_P = np.array(
    [
        [1, -8048581381 / 2820520608, 8663915743 / 2820520608, -12715105075 / 11282082432],
        [0, 0, 0, 0],
        [0, 131558114200 / 32700410799, -68118460800 / 10900136933, 87487479700 / 32700410799],
        [0, -1754552775 / 470086768, 14199869525 / 1410260304, -10690763975 / 1880347072],
        [0, 127303824393 / 49829197408, -318862633887 / 49829197408, 701980252875 / 199316789632],
        [0, -282668133 / 205662961, 2019193451 / 616988883, -1453857185 / 822651844],
        [0, 40617522 / 29380423, -110615467 / 29380423, 69997945 / 29380423],
    ]
)
_STAGES = 6
_EXPONENT = -1.0 / 5.0  # -1 / (error estimator order + 1)
_SAFETY, _MIN_FACTOR, _MAX_FACTOR = 0.9, 0.2, 10.0

# Status codes of `dormand_prince`.
OK, TOO_SMALL_STEP, NON_FINITE_START = 0, 1, 2
# Steps of the first chunk of a segment, doubling up to the last (`CompiledPropagator`).
_FIRST_CHUNK, _MAX_CHUNK = 16, 4096

# The powers x, x^2, x^3, x^4 of a step's interior and end check points (those of the scipy
# path), for y_old + h Q p(x).
_CHECK_POWERS = CHECK_POWERS[3]


@njit(cache=True)
def _rms(x, scale):
    total = 0.0
    for i in range(x.size):
        v = x[i] / scale[i]
        total += v * v
    return math.sqrt(total / x.size)


@njit(cache=True)
def _initial_step(rhs, params, t0, y0, f0, t_bound, max_step, rtol, atol):
    """scipy's ``select_initial_step`` (Hairer, Norsett and Wanner, Sec. II.4), order 4."""
    interval = abs(t_bound - t0)
    scale = atol + np.abs(y0) * rtol
    d0 = _rms(y0, scale)
    d1 = _rms(f0, scale)
    h0 = 1e-6 if d0 < 1e-5 or d1 < 1e-5 else 0.01 * d0 / d1
    h0 = min(h0, interval)
    f1 = np.empty(y0.size)
    rhs(t0 + h0, y0 + h0 * f0, params, f1)
    d2 = _rms(f1 - f0, scale) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / 5.0)
    return min(100 * h0, h1, interval, max_step)


@njit(
    types.Tuple(
        (_VECTOR, _MATRIX, _TENSOR, _VECTOR, _VECTOR, types.float64, types.int64, types.int64)
    )(
        _RHS,
        _VECTOR,
        types.float64,
        _VECTOR,
        _VECTOR,
        types.float64,
        types.float64,
        types.float64,
        types.float64,
        types.float64,
        types.int64,
    ),
    cache=True,
)
def dormand_prince(rhs, params, t0, y0, f0, h_abs, t_bound, rtol, atol, max_step, max_steps):
    """Up to `max_steps` RK45 steps from `t0` toward `t_bound` of dy/dt = ``rhs(t, y, params,
    dy)``, from the solver's state between steps: y0, its derivative f0 and the proposed step
    size h_abs, as a previous call returned them (which it continues exactly); ``h_abs = 0``
    starts afresh, with f0 evaluated and scipy's initial step (f0's values unused).

    Returns
    -------
    ts : ndarray, shape (m + 1,)
        Step boundaries, ``ts[0] = t0``.
    y_old : ndarray, shape (m, n)
        The state at the start of each step.
    Q : ndarray, shape (m, n, 4)
        Each step's interpolant ``y_old + h Q [x, x^2, x^3, x^4]``, ``x = (t - t_old) / h``.
    y, f : ndarray, shape (n,)
        The state and its derivative at ``ts[-1]``.
    h_abs : float
        The next proposed step size.
    nfev : int
        Right-hand side evaluations.
    status : int
        `OK`; `TOO_SMALL_STEP`: the step size underflowed at ``ts[-1]``; `NON_FINITE_START`:
        the derivative at a fresh start is not finite (no step).
    """
    n = y0.size
    f, nfev = f0.copy(), 0
    if h_abs == 0.0:
        rhs(t0, y0, params, f)
        if not np.all(np.isfinite(f)):
            no_steps, no_q = np.empty((0, n)), np.empty((0, n, 4))
            return np.full(1, t0), no_steps, no_q, y0.copy(), f, 0.0, 1, NON_FINITE_START
        h_abs = _initial_step(rhs, params, t0, y0, f, t_bound, max_step, rtol, atol)
        nfev = 2
    ts = np.empty(max_steps + 1)
    y_old = np.empty((max_steps, n))
    Q = np.empty((max_steps, n, 4))
    ts[0] = t0
    K = np.empty((_STAGES + 1, n))
    t, y, m, status = t0, y0.copy(), 0, OK
    while t < t_bound and m < max_steps:
        min_step = 10.0 * abs(np.nextafter(t, np.inf) - t)
        if h_abs > max_step:
            h_abs = max_step
        elif h_abs < min_step:
            h_abs = min_step
        rejected = False
        while True:
            if h_abs < min_step:
                status = TOO_SMALL_STEP
                break
            t_new = min(t + h_abs, t_bound)
            h = t_new - t
            h_abs = abs(h)
            K[0] = f
            for s in range(1, _STAGES):
                dy = np.zeros(n)
                for r in range(s):
                    dy += _A[s, r] * K[r]
                rhs(t + _C[s] * h, y + dy * h, params, K[s])
            acc = np.zeros(n)
            for r in range(_STAGES):
                acc += _B[r] * K[r]
            y_new = y + h * acc
            rhs(t + h, y_new, params, K[_STAGES])
            f_new = K[_STAGES].copy()
            nfev += _STAGES
            err = np.zeros(n)
            for r in range(_STAGES + 1):
                err += _E[r] * K[r]
            scale = atol + np.maximum(np.abs(y), np.abs(y_new)) * rtol
            error_norm = _rms(err * h, scale)
            if error_norm < 1.0:
                if error_norm == 0.0:
                    factor = _MAX_FACTOR
                else:
                    factor = min(_MAX_FACTOR, _SAFETY * error_norm**_EXPONENT)
                if rejected:
                    factor = min(1.0, factor)
                h_abs *= factor
                break
            # NOTE: written out so that a NaN norm (a non-finite stage) shrinks the step by
            # the minimum factor, as Python's max(0.2, nan) does on the scipy path.
            factor = _SAFETY * error_norm**_EXPONENT
            h_abs *= factor if factor > _MIN_FACTOR else _MIN_FACTOR
            rejected = True
        if status != OK:
            break
        y_old[m] = y
        Q[m] = K.T @ _P
        ts[m + 1] = t_new
        m += 1
        t, y, f = t_new, y_new, f_new
    return ts[: m + 1].copy(), y_old[:m].copy(), Q[:m].copy(), y, f, h_abs, nfev, status


class DenseSteps:
    """The segment's solution: step ``k`` interpolates on ``[bounds[k], bounds[k+1]]``.

    An instant on a step boundary takes the earlier step and one outside the segment the
    nearest end step, as scipy's ``OdeSolution`` does.
    """

    __slots__ = ("Q", "bounds", "h", "t_old", "y_old")

    def __init__(self, bounds, t_old, h, y_old, Q) -> None:
        self.bounds, self.t_old, self.h, self.y_old, self.Q = bounds, t_old, h, y_old, Q

    @classmethod
    def joined(cls, parts: list[DenseSteps]) -> DenseSteps:
        """Consecutive parts as one solution (each part starts where the previous one ends)."""
        if len(parts) == 1:
            return parts[0]
        bounds = np.concatenate([parts[0].bounds[:1], *(p.bounds[1:] for p in parts)])
        fields = [
            np.concatenate([getattr(p, f) for p in parts]) for f in ("t_old", "h", "y_old", "Q")
        ]
        return cls(bounds, *fields)

    def step(self, k: int) -> DenseSteps:
        """Step `k` alone (for the root finding of `CrossingScan`)."""
        sl = slice(k, k + 1)
        return DenseSteps(
            self.bounds[k : k + 2], self.t_old[sl], self.h[sl], self.y_old[sl], self.Q[sl]
        )

    def __call__(self, t: float | np.ndarray) -> np.ndarray:
        last = self.h.size - 1
        if np.ndim(t) == 0:
            k = 0 if last == 0 else int(np.searchsorted(self.bounds, t, side="left")) - 1
            k = min(max(k, 0), last)
            x = (t - self.t_old[k]) / self.h[k]
            x2 = x * x
            x3 = x2 * x
            return self.y_old[k] + self.h[k] * (self.Q[k] @ np.array((x, x2, x3, x3 * x)))
        t = np.asarray(t, dtype=float)
        k = np.clip(np.searchsorted(self.bounds, t, side="left") - 1, 0, last)
        h = self.h[k]
        x = (t - self.t_old[k]) / h
        return self.y_old[k].T + h * np.einsum("knj,jk->nk", self.Q[k], _powers(x))


def _powers(x: np.ndarray) -> np.ndarray:
    """x, x^2, x^3, x^4 by repeated products (as `_CHECK_POWERS` and the scalar path)."""
    x2 = x * x
    x3 = x2 * x
    return np.stack([x, x2, x3, x3 * x])


class CompiledPropagator(Propagator):
    """RK45 segments stepped in compiled code (`dormand_prince`), checked chunk by chunk.

    The steps come in chunks of `_FIRST_CHUNK` steps, doubling up to `_MAX_CHUNK`, each checked
    before the next is computed: a crossing soon after the segment start costs a few steps
    beyond it, not the whole span to the planned end.

    Parameters
    ----------
    compiled : callable
        The behaviour's ``compiled()``, read at every segment start: its parameters may change
        at a discontinuity (behaviour rule 14).
    rtol, atol, max_step : float
        As `etcsim.engine.integrate.OdePropagator`'s.
    """

    def __init__(
        self,
        compiled: Callable[[], CompiledDerivative],
        *,
        rtol: float,
        atol: float,
        max_step: float = math.inf,
    ) -> None:
        self.compiled = compiled
        self.rtol, self.atol, self.max_step = float(rtol), float(atol), float(max_step)

    def _propagate_impl(self, seg: Segment, z0: np.ndarray) -> None:
        compiled = self.compiled()
        rhs, params = compiled.rhs, compiled.params
        rtol, atol, max_step = self.rtol, self.atol, self.max_step
        t0, t_end, triggers = float(seg.t0), float(seg.t1), seg.triggers
        y = np.ascontiguousarray(z0, dtype=float)
        f, h_abs = np.empty_like(y), 0.0
        if triggers:
            g = trigger_values(triggers, np.array([t0]), y[:, None])[:, 0]
        parts, t, chunk = [], t0, _FIRST_CHUNK
        while True:
            # A SIGINT handled inside numba's dispatch of the call left an exception set there
            # (a SystemError, not a KeyboardInterrupt): note it, raise once the call returns.
            ts, y_old, Q, y, f, h_abs, nfev, status = call_interruptibly(
                dormand_prince, rhs, params, t, y, f, h_abs, t_end, rtol, atol, max_step, chunk
            )
            if status == NON_FINITE_START:
                raise SolverError(t0, "RK45", "non-finite right-hand side")
            seg.stats.nfev += nfev
            part = DenseSteps(ts, ts[:-1], np.diff(ts), y_old, Q)
            if part.h.size:
                parts.append(part)
                if triggers:
                    g = _check_part(seg, part, g)
                    if seg.which is not None:
                        break
            t = float(ts[-1])
            if status != OK or t >= t_end:
                break
            chunk = min(2 * chunk, _MAX_CHUNK)
        if seg.which is None:
            seg.t1 = t
            if status == TOO_SMALL_STEP:
                raise SolverError(t, "RK45", _failure(compiled, t, y))
        # Here at least one step was taken: a failure before any raised above.
        seg.evaluate = DenseSteps.joined(parts)


def _check_part(seg: Segment, part: DenseSteps, g_start: np.ndarray) -> np.ndarray:
    """Check every step of `part` (module docstring), the triggers being `g_start` at its
    start, and cut `part` at the first crossing. Returns the triggers at the end of `part`."""
    ts, h = part.bounds, part.h

    def states(_):
        # (n, m, 4): every step's interpolant at its interior and end check points.
        at = part.y_old.T[:, :, None] + h[None, :, None] * (part.Q @ _CHECK_POWERS).transpose(
            1, 0, 2
        )
        return at.reshape(at.shape[0], -1)

    times, samples = sample_steps(seg.triggers, ts[:-1, None], ts[1:, None], g_start, states)
    k = seg.check_steps(times, samples, part.step)
    if k is not None:
        part.bounds = ts[: k + 2].copy()
        part.bounds[-1] = seg.t1
        part.t_old, part.h = part.t_old[: k + 1], part.h[: k + 1]
        part.y_old, part.Q = part.y_old[: k + 1], part.Q[: k + 1]
    return samples[:, -1, -1]


def _failure(compiled: CompiledDerivative, t: float, y: np.ndarray) -> str:
    """Why the compiled solver stopped at `t` in state `y`: a non-finite derivative, or an
    underflowing step with the size of the state (as the scipy path reports it)."""
    dz = np.empty(y.size)
    compiled.rhs(t, y, compiled.params, dz)
    if not np.isfinite(dz).all():
        return "non-finite right-hand side"
    largest = np.abs(y).max()
    return f"required step size is less than spacing between numbers (largest |z| = {largest:.3g})"
