"""The first crossing of exact triggers on a sampled stretch of a segment, none missed.

An exact trigger must fire at the first instant its function ``g`` reaches zero (spec 02 §4.6).
A sign test at sample points alone (solve_ivp's event detection at step ends, a fixed scan grid)
misses an excursion of ``g`` above zero that starts and ends between two samples. `CrossingScan`
closes that gap on samples ``g_0 .. g_K`` at evenly spaced instants ``s_0 < .. < s_K`` of one
stretch (an ODE step with three interior points, or the scan grid of an exact LTI segment):

1. Window ``[s_k, s_k+1]`` is *suspect* when ``g`` changes sign there, or when
   ``max(g_k, g_k+1) + SAFETY * D_k / 8 >= 0``, where ``D_k`` is the larger
   ``|second difference|`` of the samples at ``s_k`` and ``s_k+1``. A function with
   ``|g''| <= kappa`` on a window of width ``d`` rises at most ``kappa d^2 / 8`` above its chord
   there, and ``D_k / d^2`` is the sampled ``|g''|``.
2. Suspect windows are resolved in time order up to the first sign change: a sign change by
   brentq, any other by a bounded maximisation of ``g`` on the window; a maximum ``>= 0`` at
   ``s*`` brackets the first root in ``[s_k, s*]``, which brentq then locates.

Guarantee and tolerance: no crossing is missed on a window where ``|g''|`` stays within
``SAFETY`` (= 4) times the sampled ``|g''|`` at the window's ends, that is, unless ``g`` turns
faster between two samples than the samples around them show. Roots are located to 4 EPS on the
interpolant, as solve_ivp does, so an event time is as exact as the interpolant
(``rtol``/``atol``); a maximum is located to ``1e-9`` of its window.

The same samples check the ETC invariant ``g <= 0`` between firings (``||e_i|| <= h_i``): a sample
with ``g > invariant_tol * |scale(t)|`` before the located crossing is a `Violation`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass

import numpy as np
from scipy.optimize import brentq, minimize_scalar

from etcsim.engine.behaviour import Trigger

__all__ = [
    "SAFETY",
    "CrossingScan",
    "SolverStats",
    "Violation",
    "clearly_quiet_stretches",
    "suspect_windows",
    "violations",
]

SAFETY = 4.0
_MARGIN = SAFETY / 8.0
# Rows this short take the plain-float path of `_clearly_quiet`, longer ones the array path
# of `_all_clearly_quiet` (measured crossover: about 50 samples of one trigger).
_SHORT = 32
# Root tolerance, matching solve_ivp's event location (4 EPS in time).
_ROOT_TOL = 4 * np.finfo(float).eps
# A maximum is located to this fraction of its window.
_MAX_XTOL = 1e-9


@dataclass(frozen=True, slots=True)
class Violation:
    """A check point where an exact trigger exceeded zero and did not fire.

    Attributes
    ----------
    t : float
        The instant, in seconds.
    trigger : int
        Index of the trigger in the scanned sequence.
    excess : float
        ``g(t) / |scale(t)|``: the excess relative to the trigger's threshold.
    """

    t: float
    trigger: int
    excess: float


def suspect_windows(values: np.ndarray) -> list[tuple[int, int]]:
    """The windows that may hold the first crossing of each trigger (rule 1 of this module).

    Parameters
    ----------
    values : ndarray, shape (m, K + 1)
        Each of m trigger functions on K + 1 evenly spaced instants, K >= 2. Samples before a
        row's first negative one are skipped: a trigger already ``>= 0`` at a segment's start
        is the agent's restart test's business.

    Returns
    -------
    list of (int, int)
        Pairs (window k, trigger j), by k; a trigger's last window is its first sign change.
    """
    if values.shape[1] <= _SHORT:
        if all(map(_clearly_quiet, values.tolist())):
            return []
    elif _all_clearly_quiet(values):
        return []
    last = values.shape[1] - 1
    found = []
    for j, row in enumerate(values):
        start, rise = _quiet_run(row)
        if start is None:
            continue
        # NOTE: one bound over the whole quiet run first (its largest sample plus its largest
        # margin) clears nearly every stretch in a few array operations, at one scan per step.
        # The run's windows touch samples start..rise; the differences reach one sample beyond.
        run = row[max(start - 1, 0) : rise + 2]
        second = np.abs(run[:-2] - 2.0 * run[1:-1] + run[2:])
        if second.size and row[start : rise + 1].max() + _MARGIN * second.max() >= 0.0:
            found += [(int(k), j) for k in _near_windows(row, start, rise)]
        if rise < last:
            found.append((rise, j))
    return sorted(found)


def _clearly_quiet(row: list[float]) -> bool:
    """Every sample negative and the bound of rule 1 over the whole row below zero.

    NOTE: plain floats, not arrays: on the five samples of an ODE step this is about ten times
    faster than array operations, and it runs once per step.
    """
    top = max(row)
    bend = max(abs(a - 2.0 * b + c) for a, b, c in zip(row, row[1:], row[2:], strict=False))
    return top + _MARGIN * bend < 0.0


def _all_clearly_quiet(values: np.ndarray) -> bool:
    """`_clearly_quiet` of every row at once, in array operations for long rows."""
    return bool(clearly_quiet_stretches(values[:, None, :])[0])


def clearly_quiet_stretches(values: np.ndarray) -> np.ndarray:
    """Which of many stretches `suspect_windows` clears outright: every trigger's samples
    negative and its rule-1 bound over the whole stretch below zero.

    Parameters
    ----------
    values : ndarray, shape (m, s, K + 1)
        m trigger functions on s stretches of K + 1 samples each (K >= 2).

    Returns
    -------
    ndarray of bool, shape (s,)
    """
    bend = np.abs(values[:, :, :-2] - 2.0 * values[:, :, 1:-1] + values[:, :, 2:]).max(axis=2)
    return (values.max(axis=2) + _MARGIN * bend < 0.0).all(axis=0)


def _quiet_run(row: np.ndarray) -> tuple[int | None, int]:
    """First negative sample and the last one before the next non-negative sample."""
    start = 0
    if row[0] >= 0.0:
        start = int((row < 0.0).argmax())
        if row[start] >= 0.0:
            return None, 0
    nonneg = row[start:] >= 0.0
    after = int(nonneg.argmax())
    return start, (start + after - 1 if nonneg[after] else row.size - 1)


def _near_windows(row: np.ndarray, start: int, rise: int) -> np.ndarray:
    """Windows k in [start, rise) whose own bound (rule 1) reaches zero."""
    second = np.abs(row[:-2] - 2.0 * row[1:-1] + row[2:])
    k = np.arange(start, rise)
    # The larger second difference at the window's two ends (samples k and k + 1); none is
    # defined at s_0 and s_K, where the one inside the stretch serves.
    at_lo = second[np.clip(k - 1, 0, second.size - 1)]
    at_hi = second[np.clip(k, 0, second.size - 1)]
    upper = np.maximum(row[k], row[k + 1])
    return k[upper + _MARGIN * np.maximum(at_lo, at_hi) >= 0.0]


def violations(
    triggers: Sequence[Trigger],
    times: np.ndarray,
    values: np.ndarray,
    invariant_tol: float,
    until: float,
) -> list[Violation]:
    """Samples before `until` where ``g > invariant_tol * |scale|``: the ETC invariant broken.

    Parameters
    ----------
    triggers : sequence of Trigger
        The m triggers sampled.
    times : ndarray, shape (K + 1,)
        Sample instants.
    values : ndarray, shape (m, K + 1)
        Trigger functions at `times`.
    invariant_tol : float
        The tolerated excess, as a fraction of each trigger's `Trigger.scale` (1 without one).
    until : float
        Samples from this instant on are not checked (the segment's end), in seconds.
    """
    n = int(np.searchsorted(times, until))
    if n == 0 or values[:, :n].max() <= 0.0:
        return []
    found = []
    for j, trig in enumerate(triggers):
        scale = np.abs(trig.scale(times[:n])) if trig.scale is not None else 1.0
        excess = values[j, :n] / scale
        for k in np.flatnonzero(excess > invariant_tol):
            found.append(Violation(float(times[k]), j, float(excess[k])))
    return found


@dataclass(slots=True)
class SolverStats:
    """Solver statistics of segments, summed with ``+=`` into ``summary.json`` (``solver``).

    Attributes
    ----------
    segments : int
        Segments planned.
    nfev : int
        Right-hand side evaluations (ODE segments) and evaluations of the solution by the
        trigger scan of exact LTI segments and by the crossing search.
    roots, maxima : int
        Roots located and suspect windows maximised by the crossing search.
    """

    segments: int = 0
    nfev: int = 0
    roots: int = 0
    maxima: int = 0

    def __iadd__(self, other: SolverStats) -> SolverStats:
        self.segments += other.segments
        self.nfev += other.nfev
        self.roots += other.roots
        self.maxima += other.maxima
        return self

    def as_dict(self) -> dict[str, int]:
        """The counters by name, as ``summary.json`` lists them."""
        return asdict(self)


class CrossingScan:
    """Suspect windows of several triggers on one stretch, resolved one window at a time.

    Parameters
    ----------
    triggers : sequence of Trigger
        The exact triggers sampled.
    times : ndarray, shape (K + 1,)
        Evenly spaced sample instants.
    windows : list of (int, int)
        The suspect (window, trigger) pairs of `suspect_windows`, not empty.
    values : ndarray, shape (m, K + 1)
        The trigger functions at `times`.
    evaluate : callable
        The segment's state ``z(t)`` on ``[times[0], times[-1]]``.

    Notes
    -----
    Life cycle: `next_start` is the start of the earliest unresolved suspect window (None once
    all are resolved); `resolve_next` resolves it and returns ``(root, trigger)`` for the earliest
    root in it, or None, after which the next window is pending. Both resolving methods count
    their work (state evaluations, roots, maxima) into the `SolverStats` they are given.
    """

    def __init__(
        self,
        triggers: Sequence[Trigger],
        times: np.ndarray,
        windows: list[tuple[int, int]],
        values: np.ndarray,
        evaluate: Callable[[float], np.ndarray],
    ) -> None:
        self.triggers = triggers
        self.times = times
        self.values = values
        self.evaluate = evaluate
        self._pending = windows[::-1]

    @property
    def next_start(self) -> float | None:
        """Start of the earliest unresolved suspect window, or None."""
        return float(self.times[self._pending[-1][0]]) if self._pending else None

    def resolve_next(self, stats: SolverStats) -> tuple[float, int] | None:
        """Resolve the earliest suspect window: its earliest root and trigger, or None; the
        work goes into `stats`."""
        k = self._pending[-1][0]
        lo, hi = float(self.times[k]), float(self.times[k + 1])
        best = None
        while self._pending and self._pending[-1][0] == k:
            j = self._pending.pop()[1]
            root = self._root(j, lo, hi, bool(self.values[j, k + 1] >= 0.0), stats)
            if root is not None and (best is None or root < best[0]):
                best = (root, j)
        if best is not None:
            self._pending.clear()
        return best

    def first_crossing(self, stats: SolverStats) -> tuple[float, int] | None:
        """Resolve every suspect window in order up to the first root; the work goes into
        `stats`."""
        while self._pending:
            found = self.resolve_next(stats)
            if found is not None:
                return found
        return None

    def _root(self, j: int, lo: float, hi: float, rises: bool, stats: SolverStats) -> float | None:
        g, evaluate = self.triggers[j].g, self.evaluate

        def g_at(s: float) -> float:
            stats.nfev += 1
            return float(g(s, evaluate(s)))

        if not rises:
            stats.maxima += 1
            res = minimize_scalar(
                lambda s: -g_at(s),
                bounds=(lo, hi),
                method="bounded",
                options={"xatol": _MAX_XTOL * (hi - lo)},
            )
            if -res.fun < 0.0:
                return None
            hi = float(res.x)
        stats.roots += 1
        root = brentq(g_at, lo, hi, xtol=_ROOT_TOL, rtol=_ROOT_TOL)
        return float(root)
