"""Consensus benchmark: the §2.7 six-agent ETC-A run, exact monitoring against the sampled 1 ms
scheme of the thesis author's script (M2 with zero-order-hold control, spec 02 §8.1.6).

Both run in the same process, side by side, with a tight-tolerance exact run (rtol 1e-12) as the
reference for event times. For each of an agent's first K reference events the error is the
distance to the nearest event of the same agent in the other run (sequences of different schemes
drift apart and may gain or lose events, so index matching would compare unrelated events).

    python tools/bench/consensus.py [--first 5]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from etcsim.analysis.metrics import broadcast_times
from etcsim.runner import simulate
from etcsim.scenario import load_scenario
from etcsim.threads import limit_threads

SCENARIO = Path(__file__).resolve().parents[2] / "scenarios" / "consensus_six_agents.yaml"
RUNS = {
    "reference (exact, rtol 1e-12)": ["solver.rtol=1e-12", "solver.atol=1e-14"],
    "etcsim exact (M1, rtol 1e-9)": [],
    "sampled 1 ms + ZOH (M2)": [
        "monitoring.mode=sampled",
        "monitoring.Ts=0.001",
        "monitoring.zoh_control=true",
    ],
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--first",
        type=int,
        nargs="+",
        default=[1, 5],
        help="numbers K of first events per agent compared",
    )
    args = parser.parse_args()
    results = {}
    for label, overrides in RUNS.items():
        scenario = load_scenario(SCENARIO, overrides + ["output.dt=0.01"])
        start = time.perf_counter()
        run = simulate(scenario)
        results[label] = (time.perf_counter() - start, run)
    ref_wall, ref = results["reference (exact, rtol 1e-12)"]
    ref_times = broadcast_times(ref.events, ref.topology.n)
    base = results["etcsim exact (M1, rtol 1e-9)"][0]
    head = "".join(f" {'max|dt| K=' + str(k):>13s} {'mean':>9s}" for k in args.first)
    print(f"{'run':32s} {'wall s':>8s} {'x exact':>8s} {'events':>7s}{head}")
    for label, (wall, run) in results.items():
        times = broadcast_times(run.events, run.topology.n)
        cells = ""
        for k in args.first:
            nearest = [
                np.abs(r[:k, None] - t[None, :]).min(axis=1)
                for t, r in zip(times, ref_times, strict=True)
                if t.size
            ]
            errs = np.concatenate(nearest)
            cells += f" {errs.max():13.2e} {errs.mean():9.2e}"
        events = run.summary["totals"]["broadcasts"]
        print(f"{label:32s} {wall:8.2f} {wall / base:8.2f} {events:7d}{cells}")


if __name__ == "__main__":
    with limit_threads():  # etcsim.threads: one BLAS thread unless the user set one
        main()
