"""SLAP benchmark (spec 05 §7.2): IPOPT solve time per MPC step and wall time of a 400 s run.

Runs ``scenarios/slap_sim1_a.yaml`` (1 tracker, 1 target, model A) and ``slap_sim2_b.yaml``
(2 trackers, 2 targets, model B), each as a whole ``etcsim run`` process (interpreter start,
imports, scenario parsing, the build of the OCP, simulation, metrics and the run folder, written
to a temporary folder), `--repeat` times in turn. Per scenario it prints the median over the
repeats of the run's ``mpc_solve_ms_median`` and ``mpc_solve_ms_p95`` (one solve per 2 s step at
the fusion centre, multi-start included) and of the wall time, beside the goals: median solve
under 50 ms, each 400 s run under 60 s, with the ratios median / goal (below 1 meets them).

For scale, the same bench run measures the CPF MPC of Chapter 3 as ``tools/bench/mpc.py`` does:
one ``etcsim run`` of ``scenarios/cpf_delay.yaml`` (Mission A, 5 vehicles, 81 s, 2030 solves),
whose ``mpc_solve_ms_median`` and ``_p95`` are printed with the SLAP / CPF ratios. The children
inherit one BLAS thread (`limit_threads`).

    python tools/bench/slap.py [--repeat 1] [--scenario slap_sim1_a slap_sim2_b] [--no-cpf]
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
from dataclasses import dataclass
from pathlib import Path

from processes import etcsim_run

from etcsim.threads import limit_threads

ROOT = Path(__file__).resolve().parents[2]

WORKLOADS = {
    "slap_sim1_a": "slap_sim1_a (Sim 1-A), 400 s, 1 tracker, model A",
    "slap_sim2_b": "slap_sim2_b (Sim 2-B), 400 s, 2 trackers, model B",
}
"""Scenario -> label."""

CPF = "cpf_delay"
CPF_LABEL = "cpf_delay (Mission A), 81 s, 5 vehicles, CPF MPC"

SOLVE_GOAL_MS = 50.0
"""Goal for the median IPOPT solve of one SLAP MPC step, ms."""

WALL_GOAL_S = 60.0
"""Goal for the wall time of one 400 s SLAP run, s."""


@dataclass(frozen=True)
class Timing:
    """One ``etcsim run`` process: wall time (s), solve-time median and p95 (ms), counts."""

    wall: float
    median_ms: float
    p95_ms: float
    solves: int
    failures: int


def _run(name: str) -> Timing:
    """Run scenario `name` as one ``etcsim run`` process; its wall time and MPC metrics."""
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / name
        wall = etcsim_run(ROOT / "scenarios" / f"{name}.yaml", folder)
        metrics = json.loads((folder / "summary.json").read_text())["metrics"]
    return Timing(
        wall,
        metrics["mpc_solve_ms_median"],
        metrics["mpc_solve_ms_p95"],
        metrics["mpc_solves"],
        metrics["mpc_failures"],
    )


def _median(timings: list[Timing], field: str) -> float:
    return statistics.median(getattr(t, field) for t in timings)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=1, help="runs per scenario (median)")
    parser.add_argument("--scenario", nargs="+", choices=WORKLOADS, default=list(WORKLOADS))
    parser.add_argument("--no-cpf", action="store_true", help="skip the CPF reference run")
    args = parser.parse_args()
    if args.repeat < 1:
        parser.error(f"--repeat must be at least 1, found {args.repeat}")
    results = {name: [_run(name) for _ in range(args.repeat)] for name in args.scenario}
    cpf = None if args.no_cpf else _run(CPF)

    print(
        f"{'run':52s} {'runs':>4s} {'solves':>6s} {'fail':>4s} {'median ms':>9s} {'p95 ms':>7s} "
        f"{'wall s':>7s} {'min s':>6s}"
    )
    for name, timings in results.items():
        print(
            f"{WORKLOADS[name]:52s} {len(timings):4d} {timings[0].solves:6d} "
            f"{sum(t.failures for t in timings):4d} {_median(timings, 'median_ms'):9.2f} "
            f"{_median(timings, 'p95_ms'):7.2f} {_median(timings, 'wall'):7.2f} "
            f"{min(t.wall for t in timings):6.2f}"
        )
    if cpf is not None:
        print(
            f"{CPF_LABEL:52s} {1:4d} {cpf.solves:6d} {cpf.failures:4d} {cpf.median_ms:9.2f} "
            f"{cpf.p95_ms:7.2f} {cpf.wall:7.2f} {cpf.wall:6.2f}"
        )

    print(
        f"\n{'ratios (solve, wall: below 1 meets the goal)':52s} {'solve/50ms':>10s} "
        f"{'wall/60s':>9s}" + ("" if cpf is None else f" {'median/CPF':>10s} {'p95/CPF':>8s}")
    )
    for name, timings in results.items():
        median, p95 = _median(timings, "median_ms"), _median(timings, "p95_ms")
        row = (
            f"{WORKLOADS[name]:52s} {median / SOLVE_GOAL_MS:10.2f} "
            f"{_median(timings, 'wall') / WALL_GOAL_S:9.2f}"
        )
        if cpf is not None:
            row += f" {median / cpf.median_ms:10.1f} {p95 / cpf.p95_ms:8.1f}"
        print(row)


if __name__ == "__main__":
    with limit_threads():  # etcsim.threads: one BLAS thread unless the user set one
        main()
