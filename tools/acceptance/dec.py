"""Acceptance of Chapter 6 (spec 06 §10.2): the periodic and event-triggered scenarios over seeds.

Runs ``etcsim sweep`` over seeds 10 .. 19 (``--first-seed``, ``--seeds``) of
``scenarios/dec_2d_1.yaml``, ``dec_2d_3.yaml``, ``dec_3d_1.yaml``, ``dec_3d_3.yaml`` (S2D-1 ..
S3D-3), ``dec_2d_3_etc.yaml`` and ``dec_3d_3_etc.yaml`` (E2D-3, E3D-3), the thesis-literal
``dec_2d_3_etc_thesis.yaml`` (bounded by the Chapter 6 issue: tail <= 1.2 m, 10-50 DEKF
broadcasts per tracker) and ``dec_3d_3_etc_thesis.yaml`` (reported, not bounded), and
``dec_2d_3_etc_lossy.yaml`` (tail < 10 m; its late, lost and stale messages reported), checks
every §10.2 line seed by seed, and prints per line the spec's target,
the measured range over the seeds (min-max) and the number of seeds that meet it. A line passes
when at least ceil(0.9 N) of N seeds meet it (9 of 10, as §10.2 says). The lines read the
``dec`` metrics of each point's summary (windows from the scenarios' ``dec.report``):

* S2D-1: "no divergence" is ``xtilde_max_after`` < 3 m, "tail mean" is ``xtilde_tail_mean``,
  and the range line is ``range_tail_min`` >= 28.5 and ``range_tail_max`` <= 31.8. The
  scenario's window (``after``) starts at 160 s, that of the spec's range line at 225 s: the
  range is checked over the longer window, so the check is stricter than the spec's line.
* S2D-3, S3D-1, S3D-3: one metric per line. A scalar metric is the maximum over the trackers,
  the right side of an upper bound; the lower end of a range line is the minimum over the
  trackers of their ``range_tail_min`` (per-tracker values in the summary's ``agents``).
* Comparisons of the same seed: S2D-3's ``pos_cov_sqrt_lmax_final`` (largest over its trackers)
  <= 0.7 times S2D-1's, and S3D-3's < S3D-1's (shown as ratios).
* S3D-3 against S3D-1 on the medians over the seeds, one check each over all the seeds (not per
  seed): of ``xtilde_tail_mean``, and of ||x-tilde(20 s)||, read from each point's
  ``signals.parquet`` (column ``xtilde`` at t = 20 s, the largest over the trackers).

``--scenarios`` runs a subset of the four; a comparison that needs a scenario left out is
skipped, with a note. ``--quick`` runs 2 seeds (a smoke test; ``--seeds`` still wins). A sweep
resumes: points already finished under ``--out`` are read, not run again, so pass ``--fresh``
after the model changed.

Usage::

    python tools/acceptance/dec.py [--seeds 10] [--first-seed 10] [--workers 2]
        [--out runs/acceptance_dec] [--scenarios dec_2d_1 ...] [--quick] [--fresh]

Exit status 0 when every line checked passes, 1 otherwise.
"""

from __future__ import annotations

import json
import math
import statistics
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
from seeded_sweep import acceptance_main, runnable_lines

SCENARIOS = {
    "dec_2d_1": "S2D-1",
    "dec_2d_3": "S2D-3",
    "dec_3d_1": "S3D-1",
    "dec_3d_3": "S3D-3",
    "dec_2d_3_etc": "E2D-3",
    "dec_3d_3_etc": "E3D-3",
    "dec_2d_3_etc_thesis": "E2D-3 literal",
    "dec_3d_3_etc_thesis": "E3D-3 literal",
    "dec_2d_3_etc_lossy": "E2D-3 lossy",
}
"""Shipped scenario file (without ``.yaml``) -> the spec's name."""

T_EARLY = 20.0
"""Time of the spec's median ||x-tilde(20 s)|| comparison, s."""


@dataclass(frozen=True)
class Point:
    """One finished sweep point: seed, scalar metrics, ``agents`` entries by id, x-tilde(20 s)."""

    seed: int
    metrics: dict[str, float]
    agents: dict[str, dict[str, float]]
    xtilde_early: float


@dataclass(frozen=True)
class Line:
    """One §10.2 line checked seed by seed.

    `value` maps a seed's points by scenario name to the measured value (a tuple for a range
    line), `holds` says whether a value meets the target, and `show` writes the values of all
    seeds as the measured range.
    """

    label: str
    quantity: str
    target: str
    needs: tuple[str, ...]
    value: Callable[[dict[str, Point]], tuple[float, ...]]
    holds: Callable[[tuple[float, ...]], bool]
    show: Callable[[list[tuple[float, ...]]], str]


@dataclass(frozen=True)
class Median:
    """One §10.2 comparison over all the seeds: median of `measure` in `better` < in `worse`,
    or, with a `factor`, at most `factor` times it."""

    label: str
    quantity: str
    target: str
    better: str
    worse: str
    measure: Callable[[Point], float]
    factor: float | None = None

    def holds(self, a: float, b: float) -> bool:
        return a < b if self.factor is None else a <= self.factor * b

    @property
    def needs(self) -> tuple[str, ...]:
        return (self.better, self.worse)


def _span(values: list[tuple[float, ...]]) -> str:
    v = [x[0] for x in values]
    return f"{min(v):.3g}-{max(v):.3g}"


def _interval(values: list[tuple[float, ...]]) -> str:
    return f"[{min(v[0] for v in values):.4g}, {max(v[1] for v in values):.4g}]"


def _ratio_span(values: list[tuple[float, ...]]) -> str:
    return f"ratio {_span(values)}"


def at_most(
    scenario: str, quantity: str, target: str, metric: str, bound: float, strict: bool = False
) -> Line:
    """Line ``metric <= bound`` (``<`` when `strict`) in `scenario`, per seed."""
    return Line(
        SCENARIOS[scenario],
        quantity,
        target,
        (scenario,),
        lambda runs: (runs[scenario].metrics[metric],),
        (lambda v: v[0] < bound) if strict else (lambda v: v[0] <= bound),
        _span,
    )


def within(scenario: str, quantity: str, lo: float, hi: float, label: str = "") -> Line:
    """Line ||p_i - q|| within [lo, hi] in `scenario` for every tracker i, per seed."""

    def value(runs: dict[str, Point]) -> tuple[float, ...]:
        agents = runs[scenario].agents.values()
        return (
            min(a["range_tail_min"] for a in agents),
            max(a["range_tail_max"] for a in agents),
        )

    return Line(
        label or SCENARIOS[scenario],
        quantity,
        f"within [{lo:g}, {hi:g}] m",
        (scenario,),
        value,
        lambda v: lo <= v[0] and v[1] <= hi,
        _interval,
    )


def per_tracker(scenario: str, quantity: str, metric: str, lo: float, hi: float) -> Line:
    """Line: every tracker's `metric` (its agent entry, e.g. ``broadcasts_dekf``) in [lo, hi]."""

    def value(runs: dict[str, Point]) -> tuple[float, ...]:
        counts = [a[metric] for a in runs[scenario].agents.values()]
        return (min(counts), max(counts))

    target = f"<= {hi:g} each" if lo <= 0 else f"{lo:g}-{hi:g} each"
    return Line(
        SCENARIOS[scenario],
        quantity,
        target,
        (scenario,),
        value,
        lambda v: lo <= v[0] and v[1] <= hi,
        _interval,
    )


def reported(scenario: str, quantity: str, metric: str) -> Line:
    """A measured value shown beside the others, with no bound (it always passes)."""
    return Line(
        SCENARIOS[scenario],
        quantity,
        "reported",
        (scenario,),
        lambda runs: (runs[scenario].metrics[metric],),
        lambda v: True,
        _span,
    )


def ratio(
    scenario: str, base: str, quantity: str, target: str, bound: float, strict: bool = False
) -> Line:
    """Line: ``pos_cov_sqrt_lmax_final`` of `scenario` / that of `base`, same seed, <= bound."""
    metric = "pos_cov_sqrt_lmax_final"
    return Line(
        f"{SCENARIOS[scenario]} vs {SCENARIOS[base]}",
        quantity,
        target,
        (scenario, base),
        lambda runs: (runs[scenario].metrics[metric] / runs[base].metrics[metric],),
        (lambda v: v[0] < bound) if strict else (lambda v: v[0] <= bound),
        _ratio_span,
    )


XT = "||x~||"
XTI = "||x~_i||"
COORD = "max_ij |gamma_i - gamma_j|"
LINES: list[Line | Median] = [
    at_most(
        "dec_2d_1",
        f"no divergence: {XT} < 3 m for t >= 160 s",
        "holds",
        "xtilde_max_after",
        3.0,
        strict=True,
    ),
    at_most("dec_2d_1", f"tail mean {XT}", "<= 1.2 m", "xtilde_tail_mean", 1.2),
    within("dec_2d_1", "||p - q|| for t >= 160 s (spec: 225 s)", 28.5, 31.8),
    at_most(
        "dec_2d_3", f"time after which {XTI} < 3 m for good", "<= 30 s", "xtilde_settle_time", 30.0
    ),
    at_most("dec_2d_3", f"tail mean {XTI}", "<= 0.6 m", "xtilde_tail_mean", 0.6),
    at_most("dec_2d_3", f"max {XTI} for t >= 225 s", "<= 1.3 m", "xtilde_max_after", 1.3),
    at_most("dec_2d_3", "tail mean ||e_i||", "<= 0.7", "e_tail_mean", 0.7),
    within("dec_2d_3", "||p_i - q|| for t >= 225 s", 28.8, 31.2),
    at_most("dec_2d_3", f"{COORD} < 0.2 rad from", "<= 30 s", "coord_settle_time", 30.0),
    at_most("dec_2d_3", f"tail {COORD}", "<= 0.03 rad", "coord_err_tail", 0.03),
    at_most(
        "dec_2d_3",
        "mean |gamma'_i - omega_bar| for t >= 100 s",
        "<= 0.005 rad/s",
        "gamma_dot_dev_mean",
        0.005,
    ),
    at_most(
        "dec_2d_3",
        "tail angles between p_i - q and p_j - q, from 120 deg",
        "<= 6 deg",
        "tail_angle_dev_deg",
        6.0,
    ),
    at_most(
        "dec_2d_3",
        "final sqrt(lmax) of position P_i: (max - min) / mean",
        "<= 0.05",
        "pos_cov_sqrt_lmax_spread",
        0.05,
    ),
    ratio("dec_2d_3", "dec_2d_1", "final sqrt(lmax) of position P_i, N=3 / N=1", "<= 0.7", 0.7),
    at_most("dec_3d_1", f"tail mean {XT}", "<= 3.0", "xtilde_tail_mean", 3.0),
    at_most(
        "dec_3d_1", f"{XT} < 8 for all t >= 100 s", "holds", "xtilde_max_after", 8.0, strict=True
    ),
    within("dec_3d_1", "||p - q|| for t >= 100 s", 78.0, 98.0),
    within("dec_3d_3", "||p_i - q|| for t >= 100 s", 78.0, 98.0),
    at_most("dec_3d_3", f"tail mean {XTI}", "<= 2.5", "xtilde_tail_mean", 2.5),
    at_most("dec_3d_3", f"max {XTI} for t >= 100 s", "<= 6", "xtilde_max_after", 6.0),
    at_most("dec_3d_3", "coordination < 0.2 rad from", "<= 25 s", "coord_settle_time", 25.0),
    at_most("dec_3d_3", "tail pairwise coordination error", "<= 0.04 rad", "coord_err_tail", 0.04),
    Median(
        "S3D-3 vs S3D-1",
        f"median over seeds of tail mean {XT}",
        "N=3 < N=1",
        "dec_3d_3",
        "dec_3d_1",
        lambda p: p.metrics["xtilde_tail_mean"],
    ),
    Median(
        "S3D-3 vs S3D-1",
        f"median over seeds of {XT}(20 s)",
        "N=3 < N=1",
        "dec_3d_3",
        "dec_3d_1",
        lambda p: p.xtilde_early,
    ),
    ratio(
        "dec_3d_3",
        "dec_3d_1",
        "final sqrt(lmax) of position P_i, N=3 / N=1",
        "< 1 (N=3 < N=1)",
        1.0,
        strict=True,
    ),
    at_most(
        "dec_3d_3",
        "final sqrt(lmax) of position P_i: (max - min) / mean",
        "<= 0.10",
        "pos_cov_sqrt_lmax_spread",
        0.10,
    ),
    # Chapter 6 (2 of 2): the event-triggered runs (spec 06 §10.2 E2D-3, E3D-3; D6).
    per_tracker("dec_2d_3_etc", "DEKF broadcasts per tracker (of 226)", "broadcasts_dekf", 8, 45),
    per_tracker("dec_2d_3_etc", "coord broadcasts per tracker", "broadcasts_coord", 0, 15),
    at_most("dec_2d_3_etc", f"tail mean {XTI}", "<= 1.5 m", "xtilde_tail_mean", 1.5),
    at_most("dec_2d_3_etc", f"max {XTI} for t >= 225 s", "<= 7 m", "xtilde_max_after", 7.0),
    within("dec_2d_3_etc", "||p_i - q|| for t >= 225 s", 27.0, 33.0),
    at_most("dec_2d_3_etc", f"tail {COORD}", "<= 0.16 rad", "coord_err_tail", 0.16),
    at_most("dec_2d_3_etc", f"{COORD} for t >= 100 s", "<= 0.25 rad", "coord_err_after", 0.25),
    Median(
        "E2D-3 vs S2D-3",
        f"median tail mean {XT}, ratio",
        "<= 4",
        "dec_2d_3_etc",
        "dec_2d_3",
        lambda p: p.metrics["xtilde_tail_mean"],
        factor=4.0,
    ),
    at_most("dec_2d_3_etc", "D6: max |gamma~| - h", "<= 0.03", "gamma_error_excess_max", 0.03),
    at_most(
        "dec_2d_3_etc",
        "D6: max delta - g after the trigger",
        "< 0",
        "kld_excess_max",
        0.0,
        strict=True,
    ),
    per_tracker("dec_3d_3_etc", "DEKF broadcasts per tracker (of 101)", "broadcasts_dekf", 8, 30),
    per_tracker("dec_3d_3_etc", "coord broadcasts per tracker", "broadcasts_coord", 0, 10),
    at_most("dec_3d_3_etc", f"tail mean {XTI}", "<= 3.5", "xtilde_tail_mean", 3.5),
    at_most("dec_3d_3_etc", f"max {XTI} for t >= 100 s", "<= 9", "xtilde_max_after", 9.0),
    at_most(
        "dec_3d_3_etc", "tail pairwise coordination error", "<= 0.16 rad", "coord_err_tail", 0.16
    ),
    within("dec_3d_3_etc", "||p_i - q|| for t >= 100 s", 78.0, 98.0),
    at_most("dec_3d_3_etc", "D6: max |gamma~| - h", "<= 0.03", "gamma_error_excess_max", 0.03),
    at_most(
        "dec_3d_3_etc",
        "D6: max delta - g after the trigger",
        "< 0",
        "kld_excess_max",
        0.0,
        strict=True,
    ),
    at_most("dec_2d_3_etc_thesis", f"tail mean {XTI}", "<= 1.2 m", "xtilde_tail_mean", 1.2),
    per_tracker("dec_2d_3_etc_thesis", "DEKF broadcasts per tracker", "broadcasts_dekf", 10, 50),
    reported("dec_3d_3_etc_thesis", f"tail mean {XTI}", "xtilde_tail_mean"),
    reported("dec_3d_3_etc_thesis", "DEKF broadcasts (all trackers)", "dekf_broadcasts"),
    at_most(
        "dec_2d_3_etc_lossy", f"tail mean {XTI}", "< 10 m", "xtilde_tail_mean", 10.0, strict=True
    ),
    reported("dec_2d_3_etc_lossy", "DEKF pairs late", "dekf_late"),
    reported("dec_2d_3_etc_lossy", "DEKF pairs lost", "dekf_lost"),
    reported("dec_2d_3_etc_lossy", "coord messages lost", "coord_lost"),
    reported("dec_2d_3_etc_lossy", "stale DEKF deliveries", "dekf_stale"),
    reported("dec_2d_3_etc_lossy", "stale coord deliveries", "coord_stale"),
]


def read_point(folder: Path, seed: int) -> Point:
    """The metrics of the run folder `folder` and its largest ||x-tilde|| at `T_EARLY`."""
    summary = json.loads((folder / "summary.json").read_text())
    signals = pq.read_table(folder / "signals.parquet", columns=["t", "xtilde"])
    t = signals.column("t").to_numpy()
    early = signals.column("xtilde").to_numpy()[np.abs(t - T_EARLY) < 1e-6]
    xtilde_early = float(early.max()) if early.size else math.nan
    return Point(seed, summary["metrics"], summary["agents"], xtilde_early)


def check(lines: list[Line | Median], points: dict[str, dict[int, Point]]) -> list[str]:
    """Print one row per line (skipping those that need a scenario not run); the failures."""
    seeds = sorted(set.intersection(*(set(p) for p in points.values())))
    need = math.ceil(0.9 * len(seeds))
    print(f"\nspec 06 §10.2, seeds {', '.join(map(str, seeds))}: a line passes on >= {need} seeds")
    print(f"  {'scenario':<15} {'quantity':<54} {'target':<22} {'measured':<20} {'pass':>5}")
    failures = []
    runnable, skipped = runnable_lines(lines, points, SCENARIOS)
    for line in runnable:
        if isinstance(line, Median):
            a = statistics.median(line.measure(points[line.better][s]) for s in seeds)
            b = statistics.median(line.measure(points[line.worse][s]) for s in seeds)
            ok = line.holds(a, b)
            measured, count = f"{a:.3g} vs {b:.3g}", "1/1" if ok else "0/1"
            bad = [] if ok else [f"medians {a:.3g} vs {b:.3g}"]
        else:
            values = [line.value({name: points[name][s] for name in line.needs}) for s in seeds]
            bad = [
                f"seed {s}: {', '.join(f'{x:.4g}' for x in v)}"
                for s, v in zip(seeds, values, strict=True)
                if not line.holds(v)
            ]
            ok = len(seeds) - len(bad) >= need
            measured, count = line.show(values), f"{len(seeds) - len(bad)}/{len(seeds)}"
        print(
            f"  {line.label:<15} {line.quantity:<54} {line.target:<22} {measured:<20} "
            f"{count:>5}{'' if ok else '  FAIL'}"
        )
        if not ok:
            failures.append(f"{line.label}: {line.quantity} {line.target}: {'; '.join(bad)}")
    for note in skipped:
        print(f"  skipped {note}")
    return failures


def main(argv: list[str] | None = None) -> int:
    """Seeds 10 .. 19 of the nine scenarios, every §10.2 line (`acceptance_main`)."""
    return acceptance_main(
        argv,
        "dec",
        __doc__,
        list(SCENARIOS),
        first_seed=10,
        read_point=read_point,
        check=lambda points: check(LINES, points),
    )


if __name__ == "__main__":
    sys.exit(main())
