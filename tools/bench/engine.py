"""Engine benchmark: etcsim against a vectorised 1 ms fixed-step loop on the same networks.

Rendezvous-type consensus (single integrators, ZOH estimator, constant threshold) on sparse random
strongly connected digraphs (a directed ring plus two random in-edges per agent), 10 s.
For each N the two run side by side: wall time, events and deliveries per second, and the event-time
error of the fixed-step loop against etcsim's exact times (first event of every agent, where the two
runs have not yet diverged). For N = 10 etcsim itself is checked against a centralised solve_ivp
reference at rtol 1e-12.

``--memory`` keeps the default output instead (signals every 10 ms, estimates on) and reports the
peak resident memory of a fresh process per N that simulates and writes the run folder. A
link-row is one estimate of one neighbour at one grid instant, the unit the estimates table grows
by; the table gives the growth over the memory before the run per link-row, and the marginal
bytes per link-row from the previous N (flat when memory is linear in the links). ``--rev`` runs
the same processes on a temporary git worktree of a revision too, the two trees alternating,
side by side. A process whose resident memory passes ``--cap-gb`` is killed and reported as
above the cap.

    python tools/bench/engine.py [--sizes 10 100 1000] [--horizon 10]
    python tools/bench/engine.py --memory [--sizes 100 300 1000] [--rev HEAD] [--cap-gb 8]
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import scipy.sparse
from scipy.integrate import solve_ivp

from etcsim.runner import simulate
from etcsim.scenario import parse_scenario

EPS = 0.5
ROOT = Path(__file__).resolve().parents[2]


def network(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Adjacency (row = receiver) of a ring plus random in-edges, and initial positions."""
    rng = np.random.default_rng(seed)
    adj = np.zeros((n, n))
    for i in range(n):
        adj[(i + 1) % n, i] = 1.0
        others = [j for j in range(n) if j != i and adj[i, j] == 0]
        for j in rng.choice(others, size=min(2, len(others)), replace=False):
            adj[i, j] = 1.0
    return adj, rng.uniform(-5.0, 5.0, size=(n, 2))


def bench_scenario(adj, x0, horizon, output: dict | None):
    """The rendezvous scenario of the benchmark; `output` None keeps the default output.

    The graph goes in as an edge list, as a large network is written: a dense adjacency would
    make the scenario (and its resolved copy in the run folder) grow with N squared.
    """
    receivers, senders = np.nonzero(adj)
    edges = [[int(j) + 1, int(i) + 1] for i, j in zip(receivers, senders, strict=True)]
    data = {
        "name": f"bench{len(adj)}",
        "model": "rendezvous",
        "horizon": horizon,
        "graph": {"edges": edges, "nodes": len(adj), "directed": True},
        # The fixed-step loop computes no inter-event bound, so neither does etcsim here.
        "rendezvous": {
            "initial_positions": x0.tolist(),
            "threshold": {"value": EPS},
            "ubar_step": 0.0,
        },
    }
    if output is not None:
        data["output"] = output
    return parse_scenario(data, "<bench>")


def run_etcsim(adj, x0, horizon):
    scenario = bench_scenario(adj, x0, horizon, {"dt": horizon, "estimates": False})
    start = time.perf_counter()
    result = simulate(dataclasses.replace(scenario))
    wall = time.perf_counter() - start
    d = result.events.to_pydict()
    times = [[] for _ in range(len(adj))]
    for t, kind, agent in zip(d["t"], d["kind"], d["agent"], strict=True):
        if kind == "broadcast":
            times[agent - 1].append(t)
    return wall, result.summary, [np.array(t) for t in times]


def run_fixed_step(adj, x0, horizon, dt=1e-3):
    """The MATLAB-style loop: exact ZOH step of length dt, trigger tested at every step.

    Vectorised over agents; the adjacency is dense up to 200 agents and sparse above, whichever
    is faster, so the baseline is the best fixed-step loop at every size.
    """
    n = len(adj)
    deg = adj.sum(axis=1)[:, None]
    decay = np.exp(-deg * dt)
    if n > 200:
        adj = scipy.sparse.csr_array(adj)
    x, held = x0.copy(), x0.copy()
    times = [[] for _ in range(n)]
    start = time.perf_counter()
    for k in range(1, round(horizon / dt) + 1):
        centre = (adj @ held) / deg
        x = centre + (x - centre) * decay
        fire = np.flatnonzero(np.linalg.norm(x - held, axis=1) >= EPS)
        held[fire] = x[fire]
        for i in fire:
            times[i].append(k * dt)
    return time.perf_counter() - start, [np.array(t) for t in times]


def centralised(adj, x0, horizon):
    """Tight-tolerance single-ODE reference of the whole network (spec 02 §4.6)."""
    n = len(adj)
    deg = adj.sum(axis=1)
    held, x, t = x0.copy(), x0.copy(), 0.0
    times = [[] for _ in range(n)]

    def rhs(_, y):
        return (-(deg[:, None] * y.reshape(n, 2)) + adj @ held).ravel()

    def event_of(i):
        def g(_, y):
            return np.linalg.norm(y.reshape(n, 2)[i] - held[i]) - EPS

        g.terminal, g.direction = True, 1.0
        return g

    events = [event_of(i) for i in range(n)]
    while True:
        sol = solve_ivp(rhs, (t, horizon), x.ravel(), events=events, rtol=1e-12, atol=1e-14)
        hits = [(te[0], i) for i, te in enumerate(sol.t_events) if len(te)]
        if not hits:
            return [np.array(ts) for ts in times]
        t, i = min(hits)
        x = sol.y_events[i][0].reshape(n, 2)
        held[i] = x[i]
        times[i].append(t)


def memory_child(n: int, horizon: float) -> None:
    """Simulate the N-agent network with the default output and write its run folder; print
    the wall time, the peak resident memory before and after (KiB) and the link-rows as JSON.

    Runs in a fresh process (`memory`), so ``ru_maxrss`` is this run's peak alone.
    """
    from etcsim.results import write_run

    adj, x0 = network(n, seed=n)
    scenario = bench_scenario(adj, x0, horizon, None)
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    start = time.perf_counter()
    result = simulate(scenario)
    with tempfile.TemporaryDirectory() as tmp:
        write_run(result, Path(tmp) / "run")
    wall = time.perf_counter() - start
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    instants = len(np.unique(result.signals.column("t").to_numpy()))
    rows = int(np.count_nonzero(adj)) * instants
    print(json.dumps({"wall": wall, "before": before, "peak": peak, "link_rows": rows}))


def memory(tree: Path, n: int, horizon: float, cap_gb: float) -> dict | None:
    """`memory_child` in a fresh process on the package of `tree`; None if it passed the cap."""
    bench = Path(__file__).resolve().parent
    code = (
        f"import sys, etcsim; assert etcsim.__file__.startswith({str(tree)!r})\n"
        f"sys.path.insert(0, {str(bench)!r})\n"
        f"from engine import memory_child; memory_child({n}, {horizon})"
    )
    env = dict(os.environ, PYTHONPATH=str(tree))  # one BLAS thread: limit_threads, below
    # cwd = the tree: `python -c` puts it first on sys.path, before the editable install.
    child = subprocess.Popen(
        [sys.executable, "-c", code], env=env, cwd=tree, stdout=subprocess.PIPE, text=True
    )
    status = Path(f"/proc/{child.pid}/status")
    while child.poll() is None:
        try:
            rss_kib = next(
                int(line.split()[1])
                for line in status.read_text().splitlines()
                if line.startswith("VmRSS:")
            )
        except (FileNotFoundError, StopIteration):
            rss_kib = 0
        if rss_kib > cap_gb * 2**20:
            child.kill()
            child.wait()
            return None
        time.sleep(0.05)
    out, _ = child.communicate()
    if child.returncode:
        raise RuntimeError(f"the N={n} run on {tree} failed (exit {child.returncode})")
    return json.loads(out.strip().splitlines()[-1])


def memory_main(sizes, horizon: float, rev: str | None, cap_gb: float) -> None:
    """The ``--memory`` table: this checkout, and `rev` beside it when given."""
    trees = {"this": ROOT}
    with contextlib.ExitStack() as stack:
        if rev is not None:
            from compare import worktree

            trees[rev[:10]] = stack.enter_context(worktree(rev))
        print(
            f"{'N':>5} {'tree':>10} {'link-rows':>10} {'wall s':>8} {'base MB':>8} "
            f"{'peak MB':>8} {'B/link-row':>10} {'marginal':>9}"
        )
        previous = {}
        for n in sizes:
            for label, tree in trees.items():
                m = memory(tree, n, horizon, cap_gb)
                if m is None:
                    print(f"{n:5d} {label:>10} {'':>10} {'':>8} {'':>8} {f'> {cap_gb:g} GB':>8}")
                    previous.pop(label, None)
                    continue
                grown = (m["peak"] - m["before"]) * 1024 / m["link_rows"]
                marginal = ""
                if label in previous:
                    last = previous[label]
                    slope = (m["peak"] - last["peak"]) * 1024 / (m["link_rows"] - last["link_rows"])
                    marginal = f"{slope:9.1f}"
                previous[label] = m
                print(
                    f"{n:5d} {label:>10} {m['link_rows']:10d} {m['wall']:8.2f} "
                    f"{m['before'] / 1024:8.0f} {m['peak'] / 1024:8.0f} {grown:10.1f} "
                    f"{marginal:>9}"
                )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+")
    parser.add_argument("--horizon", type=float, default=10.0)
    parser.add_argument("--memory", action="store_true", help="peak memory, default output")
    parser.add_argument("--rev", help="with --memory: also run on this git revision")
    parser.add_argument("--cap-gb", type=float, default=8.0, help="with --memory: kill above")
    args = parser.parse_args()
    if args.memory:
        memory_main(args.sizes or [100, 300, 1000], args.horizon, args.rev, args.cap_gb)
        return
    args.sizes = args.sizes or [10, 100, 1000]
    header = (
        f"{'N':>5} {'events':>7} {'deliv':>7} {'etcsim s':>9} {'fixed s':>8} {'ratio':>6} "
        f"{'ev/s':>8} {'deliv/s':>8} {'us/event':>9} {'fixed err max':>13} {'mean':>9}"
    )
    print(header)
    for n in args.sizes:
        adj, x0 = network(n, seed=n)
        wall, summary, exact = run_etcsim(adj, x0, args.horizon)
        fixed_wall, fixed = run_fixed_step(adj, x0, args.horizon)
        first = np.array(
            [abs(e[0] - f[0]) for e, f in zip(exact, fixed, strict=True) if e.size and f.size]
        )
        events = summary["totals"]["broadcasts"]
        deliveries = summary["totals"]["deliveries"]
        print(
            f"{n:5d} {events:7d} {deliveries:7d} {wall:9.3f} {fixed_wall:8.3f} "
            f"{wall / fixed_wall:6.2f} {events / wall:8.0f} {deliveries / wall:8.0f} "
            f"{1e6 * wall / (events + deliveries):9.1f} {first.max():13.2e} {first.mean():9.2e}"
        )
        if n <= 10:
            ref = centralised(adj, x0, args.horizon)
            same = all(r.size == e.size for r, e in zip(ref, exact, strict=True))
            err = max(np.abs(r - e).max() for r, e in zip(ref, exact, strict=True) if r.size)
            print(
                f"      N={n}: etcsim vs centralised rtol=1e-12 reference: same event counts "
                f"{same}, max |dt| = {err:.2e} s"
            )


if __name__ == "__main__":
    # Imported here: compare.py imports this module into older trees that lack etcsim.threads.
    from etcsim.threads import limit_threads

    with limit_threads():  # etcsim.threads: one BLAS thread unless the user set one
        main()
