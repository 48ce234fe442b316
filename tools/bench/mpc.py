"""MPC benchmark: IPOPT solve time per vehicle per tick, and the wall time of full Mission A.

Runs ``scenarios/cpf_delay.yaml`` (5 vehicles, 81 s, 406 ticks each) and reports the median and
95th percentile of every solve, per vehicle and overall, beside the run's wall time. Goals:
median solve <= 5 ms, full Mission A under 60 s on the 2-core development machine.

    python tools/bench/mpc.py [--set KEY=VALUE ...]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from etcsim.mechanisms import MECHANISMS
from etcsim.runner import simulate
from etcsim.scenario import load_scenario
from etcsim.threads import limit_threads

SCENARIO = Path(__file__).resolve().parents[2] / "scenarios" / "cpf_delay.yaml"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--set", dest="overrides", action="append", default=[])
    args = parser.parse_args()
    scenario = load_scenario(SCENARIO, args.overrides)
    captured = []
    original = MECHANISMS["cpf"].behaviours

    def keep(*a, **k):
        behaviours = original(*a, **k)
        captured.extend(behaviours)
        return behaviours

    MECHANISMS["cpf"].behaviours = keep
    start = time.perf_counter()
    run = simulate(scenario)
    wall = time.perf_counter() - start
    print(
        f"{'vehicle':>8s} {'solves':>7s} {'median ms':>10s} {'p95 ms':>8s} {'max ms':>8s} "
        f"{'failures':>9s}"
    )
    every = []
    for b in captured:
        ms = np.array([row[2] for row in b.report()["ticks"]])
        fails = sum(not row[3] for row in b.report()["ticks"])
        every.append(ms)
        print(
            f"{b.agent + 1:8d} {ms.size:7d} {np.median(ms):10.2f} {np.percentile(ms, 95):8.2f} "
            f"{ms.max():8.2f} {fails:9d}"
        )
    ms = np.concatenate(every)
    print(
        f"{'all':>8s} {ms.size:7d} {np.median(ms):10.2f} {np.percentile(ms, 95):8.2f} "
        f"{ms.max():8.2f}"
    )
    solve_total = ms.sum() / 1e3
    print(
        f"Mission A ({scenario.horizon:g} s simulated): wall {wall:.1f} s, of which IPOPT "
        f"{solve_total:.1f} s ({100 * solve_total / wall:.0f} %); "
        f"{run.summary['totals']['broadcasts']} broadcasts"
    )


if __name__ == "__main__":
    with limit_threads():  # etcsim.threads: one BLAS thread unless the user set one
        main()
