"""Acceptance of Chapter 5 (spec 05 §7.2): the closed-loop MPC runs Sim 1-A/B, Sim 2-A/B over seeds.

Runs ``etcsim sweep`` over seeds 1 .. 10 (``--first-seed``, ``--seeds``) of
``scenarios/slap_sim1_a.yaml``, ``slap_sim1_b.yaml``, ``slap_sim2_a.yaml`` and
``slap_sim2_b.yaml`` (400 s each), checks the §7.2 lines seed by seed, and prints per line the
bound, the measured range over the seeds (min-max), the spec's [proto] band where §7.2 gives one,
and the number of seeds that meet it. Every seed must meet every line (the issue: "every seed
must meet the test bounds"). The lines read the ``slap`` metrics of each point's summary
(`etcsim.slap.mechanism`; tail [200, 400] s, encircling window [100, 400] s):

* S1: ``constraint_violation_max`` <= 1e-6 (v, r, a_v, a_r within their bounds), all four runs.
* S2: ``distance_violations`` == 0 and ``max_distance`` < r* = 100 m, all four runs.
* The test bounds of the [proto] table: mean PosErr, PosErr(t = 100 s), mean VelErr (model B),
  mean tracker speed, mean |r| (Sim 2), revolutions of gamma (Sim 1).
* S4: ``gamma_same_sign_fraction`` >= 0.8 (Sim 1). S5: mean |beta - 90 deg| below 12 deg (2-A)
  and 10 deg (2-B). S7: ``logdet_gap_max`` < 0.05, all four runs.
* Comparisons of the same seed, shown as ratios: S3, mean PosErr of Sim 1-A < that of Sim 1-B
  (the thesis's claim; Sim 2's order is only a [proto] observation and is not checked); S6, mean
  |r| of Sim 2 < that of Sim 1, model by model (2-A vs 1-A, 2-B vs 1-B).

After the lines, a summary per run of the MPC solves and failures, the solve-time medians and
95th percentiles (ms) and the late and lost reports and commands (shown, not checked).

``--scenarios`` runs a subset of the four; a comparison that needs a run left out is skipped,
with a note. ``--quick`` runs 2 seeds (a smoke test; ``--seeds`` still wins). A sweep resumes:
points already finished under ``--out`` are read, not run again, so pass ``--fresh`` after the
model changed.

Usage::

    python tools/acceptance/slap.py [--seeds 10] [--first-seed 1] [--workers 2]
        [--out runs/acceptance_slap] [--scenarios slap_sim1_a ...] [--quick] [--fresh]

Exit status 0 when every line holds on every seed, 1 otherwise.
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from seeded_sweep import acceptance_main, runnable_lines

SCENARIOS = {
    "slap_sim1_a": "Sim1-A",
    "slap_sim1_b": "Sim1-B",
    "slap_sim2_a": "Sim2-A",
    "slap_sim2_b": "Sim2-B",
}
"""Shipped scenario file (without ``.yaml``) -> the spec's name."""

SIM1 = ("slap_sim1_a", "slap_sim1_b")
SIM2 = ("slap_sim2_a", "slap_sim2_b")
ALL = SIM1 + SIM2


@dataclass(frozen=True)
class Point:
    """One finished sweep point: its seed and the scalar metrics of its summary."""

    seed: int
    metrics: dict[str, float | None]

    def get(self, metric: str) -> float:
        """The metric as a float; NaN where the run reports None (it then fails every bound)."""
        value = self.metrics[metric]
        return math.nan if value is None else float(value)


@dataclass(frozen=True)
class Line:
    """One §7.2 line checked seed by seed.

    `value` maps a seed's points by scenario to the measured value and `holds` says whether it
    meets the bound; `band` is the spec's [proto] band ("-" where §7.2 gives none).
    """

    label: str
    quantity: str
    bound: str
    band: str
    needs: tuple[str, ...]
    value: Callable[[dict[str, Point]], float]
    holds: Callable[[float], bool]


COMPARE = {
    "<": lambda x, b: x < b,
    "<=": lambda x, b: x <= b,
    ">": lambda x, b: x > b,
    ">=": lambda x, b: x >= b,
    "==": lambda x, b: x == b,
}


def bound(
    scenario: str, quantity: str, metric: str, op: str, limit: float, band: str = "-"
) -> Line:
    """Line ``metric op limit`` in `scenario`, per seed."""
    test = COMPARE[op]
    return Line(
        SCENARIOS[scenario],
        quantity,
        f"{op} {limit:g}",
        band,
        (scenario,),
        lambda runs: runs[scenario].get(metric),
        lambda v: test(v, limit),
    )


def each(
    scenarios: tuple[str, ...],
    quantity: str,
    metric: str,
    op: str,
    limits: tuple[float, ...] | float,
    bands: tuple[str, ...] | str = "-",
) -> list[Line]:
    """One `bound` line per scenario; a lone limit or band serves them all."""
    n = len(scenarios)
    limits = limits if isinstance(limits, tuple) else (limits,) * n
    bands = bands if isinstance(bands, tuple) else (bands,) * n
    return [
        bound(s, quantity, metric, op, lim, band)
        for s, lim, band in zip(scenarios, limits, bands, strict=True)
    ]


def smaller(better: str, worse: str, quantity: str, metric: str) -> Line:
    """Line: `metric` of `better` < that of `worse`, same seed (shown as the ratio)."""
    return Line(
        f"{SCENARIOS[better]} vs {SCENARIOS[worse]}",
        quantity,
        "ratio < 1",
        "-",
        (better, worse),
        lambda runs: runs[better].get(metric) / runs[worse].get(metric),
        lambda v: v < 1.0,
    )


LINES: list[Line] = [
    *each(ALL, "S1 max excess of v, r, a_v, a_r", "constraint_violation_max", "<=", 1e-6),
    *each(ALL, "S2 samples with d >= r*", "distance_violations", "==", 0),
    *each(
        ALL,
        "S2 max distance over the run [m]",
        "max_distance",
        "<",
        100.0,
        ("71-77", "71-98", "59-95", "55-82"),
    ),
    *each(
        ALL,
        "mean PosErr, t in [200, 400] s [m]",
        "pos_err_mean_tail",
        "<",
        (0.5, 1.5, 0.8, 2.0),
        ("0.13-0.18", "0.58-0.71", "0.20-0.33", "0.75-1.08"),
    ),
    *each(
        ALL,
        "PosErr(t = 100 s) [m]",
        "pos_err_t100",
        "<",
        (3.0, 5.0, 5.0, 5.0),
        ("0.23-0.65", "0.28-1.2", "0.65-1.5", "0.37-1.2"),
    ),
    *each(
        ("slap_sim1_b", "slap_sim2_b"),
        "mean VelErr, t in [200, 400] s [m/s]",
        "vel_err_mean_tail",
        "<",
        (0.15, 0.25),
        ("0.050-0.054", "0.079-0.086"),
    ),
    *each(SIM1, "mean tracker speed [m/s]", "mean_speed", ">", 2.5, "3.3-3.4"),
    *each(SIM2, "mean tracker speed [m/s]", "mean_speed", "<", 1.0, ("0.17-0.39", "0.24-0.29")),
    *each(SIM2, "mean |r| [rad/s]", "mean_abs_r", "<", 0.05, ("0.005-0.02", "0.007-0.016")),
    *each(
        SIM1,
        "revolutions of gamma, t in [100, 400] s",
        "revolutions",
        ">=",
        (3.0, 4.0),
        ("4.8-7.5", "8.3-8.4"),
    ),
    *each(
        SIM1,
        "S4 same-sign increments of gamma, [100, 400] s",
        "gamma_same_sign_fraction",
        ">=",
        0.8,
        "0.85-1.00",
    ),
    *each(
        SIM2,
        "S5 mean |beta - 90 deg| [deg]",
        "beta_dev_mean_deg",
        "<",
        (12.0, 10.0),
        ("3.2-9.8", "1.9-5.6"),
    ),
    *each(ALL, "S7 |ln det P^-1 - ln det I|, t = 400 s", "logdet_gap_max", "<", 0.05),
    smaller("slap_sim1_a", "slap_sim1_b", "S3 mean PosErr, A / B", "pos_err_mean_tail"),
    smaller("slap_sim2_a", "slap_sim1_a", "S6 mean |r|, Sim 2 / Sim 1", "mean_abs_r"),
    smaller("slap_sim2_b", "slap_sim1_b", "S6 mean |r|, Sim 2 / Sim 1", "mean_abs_r"),
]


def read_point(folder: Path, seed: int) -> Point:
    """The metrics of the run folder `folder`."""
    return Point(seed, json.loads((folder / "summary.json").read_text())["metrics"])


def _fmt(x: float) -> str:
    return f"{x:.3g}" if abs(x) >= 1e-3 or x == 0 or math.isnan(x) else f"{x:.2e}"


def _span(values: list[float]) -> str:
    finite = [v for v in values if not math.isnan(v)]
    nans = f" +{len(values) - len(finite)} nan" if len(finite) < len(values) else ""
    if not finite:
        return "nan"
    lo, hi = min(finite), max(finite)
    return (_fmt(lo) if lo == hi else f"{_fmt(lo)}-{_fmt(hi)}") + nans


def check(lines: list[Line], points: dict[str, dict[int, Point]]) -> list[str]:
    """Print one row per line (skipping those that need a run not made); the failures."""
    seeds = sorted(set.intersection(*(set(p) for p in points.values())))
    print(f"\nspec 05 §7.2, seeds {', '.join(map(str, seeds))}: every seed must meet every line")
    print(
        f"  {'run':<16} {'quantity':<48} {'bound':<10} {'measured':<19} {'[proto]':<12} {'pass':>5}"
    )
    failures = []
    runnable, skipped = runnable_lines(lines, points, SCENARIOS)
    for line in runnable:
        values = [line.value({name: points[name][s] for name in line.needs}) for s in seeds]
        bad = [
            f"seed {s}: {v:.4g}" for s, v in zip(seeds, values, strict=True) if not line.holds(v)
        ]
        measured = _span(values)
        count = f"{len(seeds) - len(bad)}/{len(seeds)}"
        print(
            f"  {line.label:<16} {line.quantity:<48} {line.bound:<10} {measured:<19} "
            f"{line.band:<12} {count:>5}{'  FAIL' if bad else ''}"
        )
        if bad:
            failures.append(f"{line.label}: {line.quantity} {line.bound}: {'; '.join(bad)}")
    for note in skipped:
        print(f"  skipped {note}")
    return failures


def solver_summary(points: dict[str, dict[int, Point]]) -> None:
    """Print the MPC and channel counters per run: totals over the seeds, ranges of the times."""
    print("\nMPC and channel, per run over the seeds (not checked)")
    print(
        f"  {'run':<8} {'solves':>7} {'failures':>9} {'median ms':>12} {'p95 ms':>12} "
        f"{'late rep':>9} {'lost rep':>9} {'late cmd':>9} {'lost cmd':>9}"
    )
    for name, by_seed in points.items():
        runs = list(by_seed.values())

        def total(metric: str, runs: list[Point] = runs) -> int:
            return int(sum(p.get(metric) for p in runs))

        median = _span([p.get("mpc_solve_ms_median") for p in runs])
        p95 = _span([p.get("mpc_solve_ms_p95") for p in runs])
        print(
            f"  {SCENARIOS[name]:<8} {total('mpc_solves'):7d} {total('mpc_failures'):9d} "
            f"{median:>12} {p95:>12} {total('late_reports'):9d} {total('lost_reports'):9d} "
            f"{total('late_commands'):9d} {total('lost_commands'):9d}"
        )


def report(points: dict[str, dict[int, Point]]) -> list[str]:
    """The §7.2 lines, then the solver summary; the failed lines."""
    failures = check(LINES, points)
    solver_summary(points)
    return failures


def main(argv: list[str] | None = None) -> int:
    """Seeds 1 .. 10 of the four runs, every §7.2 line on every seed (`acceptance_main`)."""
    return acceptance_main(
        argv, "slap", __doc__, list(SCENARIOS), first_seed=1, read_point=read_point, check=report
    )


if __name__ == "__main__":
    sys.exit(main())
