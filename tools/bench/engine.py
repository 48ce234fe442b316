"""Engine benchmark: etcsim against a vectorised 1 ms fixed-step loop on the same networks.

Rendezvous-type consensus (single integrators, ZOH estimator, constant threshold) on sparse random
strongly connected digraphs (a directed ring plus two random in-edges per agent), 10 s.
For each N the two run side by side: wall time, events and deliveries per second, and the event-time
error of the fixed-step loop against etcsim's exact times (first event of every agent, where the two
runs have not yet diverged). For N = 10 etcsim itself is checked against a centralised solve_ivp
reference at rtol 1e-12.

    python tools/bench/engine.py [--sizes 10 100 1000] [--horizon 10]
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np
import scipy.sparse
from scipy.integrate import solve_ivp

from etcsim.runner import simulate
from etcsim.scenario import parse_scenario

EPS = 0.5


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


def run_etcsim(adj, x0, horizon):
    data = {
        "name": f"bench{len(adj)}",
        "model": "rendezvous",
        "horizon": horizon,
        "graph": {"adjacency": adj.tolist()},
        # The fixed-step loop computes no inter-event bound, so neither does etcsim here.
        "rendezvous": {
            "initial_positions": x0.tolist(),
            "threshold": {"value": EPS},
            "ubar_step": 0.0,
        },
        "output": {"dt": horizon, "estimates": False},
    }
    scenario = parse_scenario(data, "<bench>")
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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[10, 100, 1000])
    parser.add_argument("--horizon", type=float, default=10.0)
    args = parser.parse_args()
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
    main()
