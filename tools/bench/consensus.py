"""Consensus benchmark: the §2.7 six-agent ETC-A run, etcsim's exact event times against the
thesis author's fixed-step scheme, in-process and as whole processes.

In process (simulation alone): a tight-tolerance exact run (rtol 1e-12) as the reference for event
times, etcsim's default exact run (compiled RK45 segments), the same with scipy's RK45
(``solver.compiled=false``), and etcsim's sampled 1 ms scheme (M2 with zero-order-hold control,
spec 02 §8.1.6).

Whole processes, alternating, ``--repeat`` times (median wall): ``etcsim run`` of the scenario
(imports, run folder written) beside the peer, `consensus_peer.py`, the author's scheme vectorised
in numpy alone (RK4 with a fixed 1 ms step, input frozen over each step, every trigger tested at
every step), on the same gains and initial states. The ratio is etcsim / peer.

For each of an agent's first K reference events the error is the distance to the nearest event of
the same agent in the other run (sequences of different schemes drift apart and may gain or lose
events, so index matching would compare unrelated events).

    python tools/bench/consensus.py [--first 1 5] [--repeat 5]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
from processes import etcsim_run, timed

from etcsim.analysis.metrics import broadcast_times
from etcsim.consensus.mechanism import resolve_gains
from etcsim.runner import simulate
from etcsim.scenario import load_scenario
from etcsim.threads import limit_threads

HERE = Path(__file__).resolve().parent
SCENARIO = HERE.parents[1] / "scenarios" / "consensus_six_agents.yaml"
REFERENCE = "reference (exact, rtol 1e-12)"
RUNS = {
    REFERENCE: ["solver.rtol=1e-12", "solver.atol=1e-14"],
    "etcsim exact (M1, rtol 1e-9)": [],
    "etcsim exact, scipy RK45": ["solver.compiled=false"],
    "sampled 1 ms + ZOH (M2)": [
        "monitoring.mode=sampled",
        "monitoring.Ts=0.001",
        "monitoring.zoh_control=true",
    ],
}


def errors(times, ref_times, first):
    """Max and mean distance of each agent's first `first` reference events to its nearest
    event in `times`."""
    nearest = [
        np.abs(r[:first, None] - t[None, :]).min(axis=1)
        for t, r in zip(times, ref_times, strict=True)
        if t.size
    ]
    errs = np.concatenate(nearest)
    return errs.max(), errs.mean()


def row(label, wall, base, events, times, ref_times, first):
    cells = "".join(" {:13.2e} {:9.2e}".format(*errors(times, ref_times, k)) for k in first)
    print(f"{label:34s} {wall:8.2f} {wall / base:8.2f} {events:7d}{cells}")


def write_problem(path: Path, run, horizon: float) -> None:
    """The scenario's data for the peer: model, gains, graph, initial states, threshold."""
    p = run.scenario.params
    sine = p.f
    np.savez(
        path,
        A=np.array(p.A, dtype=float),
        B=np.array(p.B, dtype=float),
        gain=resolve_gains(p, run.topology).gain,
        adjacency=run.topology.adjacency,
        x0=p.initial(),
        threshold=np.array([p.threshold.c0, p.threshold.c1, p.threshold.c2]),
        sine=np.array([sine.out_component - 1, sine.in_component - 1, sine.gain]),
        horizon=horizon,
        step=1e-3,
    )


def whole_processes(ref, repeat, first) -> None:
    n, ref_times = ref.topology.n, broadcast_times(ref.events, ref.topology.n)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        problem, peer_out, folder = tmp / "problem.npz", tmp / "peer.npz", tmp / "run"
        write_problem(problem, ref, ref.scenario.horizon)
        peer = [sys.executable, str(HERE / "consensus_peer.py"), str(problem), str(peer_out)]
        walls = {"etcsim run (whole process)": [], "peer: numpy RK4 1 ms (process)": []}
        for _ in range(repeat):
            walls["etcsim run (whole process)"].append(etcsim_run(SCENARIO, folder))
            walls["peer: numpy RK4 1 ms (process)"].append(timed(peer))
        events = pq.read_table(folder / "events.parquet")
        got = np.load(peer_out)
        runs = {
            "etcsim run (whole process)": broadcast_times(events, n),
            "peer: numpy RK4 1 ms (process)": [got["t"][got["agent"] == i + 1] for i in range(n)],
        }
    base = statistics.median(walls["peer: numpy RK4 1 ms (process)"])
    print(f"\nwhole processes, median of {repeat} (ratio to the peer):")
    for label, times in runs.items():
        wall = statistics.median(walls[label])
        row(label, wall, base, sum(t.size for t in times), times, ref_times, first)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--first", type=int, nargs="+", default=[1, 5], help="first K events per agent compared"
    )
    parser.add_argument("--repeat", type=int, default=5, help="whole-process runs of each")
    args = parser.parse_args()
    results = {}
    for label, overrides in RUNS.items():
        scenario = load_scenario(SCENARIO, overrides + ["output.dt=0.01"])
        start = time.perf_counter()
        run = simulate(scenario)
        results[label] = (time.perf_counter() - start, run)
    ref = results[REFERENCE][1]
    n = ref.topology.n
    ref_times = broadcast_times(ref.events, n)
    base = results["etcsim exact (M1, rtol 1e-9)"][0]
    head = "".join(f" {'max|dt| K=' + str(k):>13s} {'mean':>9s}" for k in args.first)
    title = "in process (simulation alone)"
    print(f"{title:34s} {'wall s':>8s} {'ratio':>8s} {'events':>7s}{head}")
    for label, (wall, run) in results.items():
        times = broadcast_times(run.events, n)
        row(label, wall, base, run.summary["totals"]["broadcasts"], times, ref_times, args.first)
    whole_processes(ref, args.repeat, args.first)


if __name__ == "__main__":
    with limit_threads():  # etcsim.threads: one BLAS thread unless the user set one
        main()
