"""Metrics of a run, from its event log, its sampled signals and estimates (Arrow tables)."""

from __future__ import annotations

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from etcsim.engine.topology import Topology

__all__ = [
    "broadcast_times",
    "disagreement",
    "estimate_gaps",
    "event_summary",
    "max_estimate_gap",
    "scalar_matrix",
    "signal_matrix",
    "xi_norm",
]


def signal_matrix(signals: pa.Table, name: str, n_agents: int) -> tuple[np.ndarray, np.ndarray]:
    """Times (k,) and values (k, N, d) of the vector signal `name` (columns name_1..name_d)."""
    columns = sorted(
        (c for c in signals.column_names if c.rsplit("_", 1)[0] == name and c[-1].isdigit()),
        key=lambda c: int(c.rsplit("_", 1)[1]),
    )
    t = signals.column("t").to_numpy()
    agent = signals.column("agent").to_numpy()
    k = len(t) // n_agents
    if k * n_agents != len(t) or not np.array_equal(agent, np.tile(np.arange(1, n_agents + 1), k)):
        raise ValueError("signals are not on one common grid for every agent")
    values = np.stack([signals.column(c).to_numpy() for c in columns], axis=-1)
    return t[::n_agents], values.reshape(k, n_agents, len(columns))


def scalar_matrix(signals: pa.Table, name: str, n_agents: int) -> tuple[np.ndarray, np.ndarray]:
    """Times (k,) and values (k, N) of the scalar signal `name`."""
    t = signals.column("t").to_numpy()
    agent = signals.column("agent").to_numpy()
    k = len(t) // n_agents
    if k * n_agents != len(t) or not np.array_equal(agent, np.tile(np.arange(1, n_agents + 1), k)):
        raise ValueError("signals are not on one common grid for every agent")
    return t[::n_agents], signals.column(name).to_numpy().reshape(k, n_agents)


_PAIRS = 256  # edges per pass of `disagreement`


def disagreement(x: np.ndarray, topology: Topology) -> np.ndarray:
    """V(t) = sum over graph edges {i, j} of ||x_i - x_j|| (spec 02 §7); x shape (k, N, d)."""
    pairs = np.array(topology.undirected_pairs(), dtype=int).reshape(-1, 2)
    total = np.zeros(x.shape[0])
    # Pairs go in blocks: one array operation per block, temporaries of at most `_PAIRS` pairs.
    for start in range(0, len(pairs), _PAIRS):
        i, j = pairs[start : start + _PAIRS].T
        total += np.linalg.norm(x[:, i] - x[:, j], axis=-1).sum(axis=1)
    return total


def xi_norm(x: np.ndarray, topology: Topology) -> np.ndarray:
    """||xi(t)|| with xi_i = x_i - sum_j r_j x_j (2.32); x shape (k, N, d)."""
    r = topology.left_eigenvector()
    centre = np.einsum("j,kjd->kd", r, x)
    return np.linalg.norm((x - centre[:, None, :]).reshape(len(x), -1), axis=1)


_BLOCK = 1 << 18  # rows per pass over an estimates table, the largest table of a run


def _estimate_columns(estimates: pa.Table) -> list[np.ndarray]:
    """The components of the estimates, each shape (rows,): ``estimate`` or ``estimate_1..d``."""
    names = estimates.column_names
    if "estimate" in names:
        return [estimates.column("estimate").to_numpy()]
    count = sum(name.startswith("estimate_") for name in names)
    return [estimates.column(f"estimate_{d + 1}").to_numpy() for d in range(count)]


def estimate_gaps(estimates: pa.Table, t: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """||est_ij - reference_j|| at each row (t, agent i, neighbour j) of `estimates`, shape (rows,).

    `reference` has shape (k, N, d) on the grid `t` (k,): the quantity each estimate estimates
    (the sender's replica, or its true state), e.g. from `signal_matrix`. The rows go in blocks,
    so the temporaries stay small however many links and instants the run has.
    """
    times = estimates.column("t").to_numpy()
    neighbours = estimates.column("neighbour").to_numpy()
    columns = _estimate_columns(estimates)
    gaps = np.empty(len(times))
    for start in range(0, len(times), _BLOCK):
        rows = slice(start, start + _BLOCK)
        k = np.minimum(np.searchsorted(t, times[rows]), len(t) - 1)
        if not np.array_equal(t[k], times[rows]):
            raise ValueError("estimates are not on the grid of the reference")
        values = np.stack([column[rows] for column in columns], axis=-1)
        gaps[rows] = np.linalg.norm(values - reference[k, neighbours[rows] - 1], axis=-1)
    return gaps


def max_estimate_gap(estimates: pa.Table, t: np.ndarray, reference: np.ndarray) -> float | None:
    """max over agents i, neighbours j and the grid of ||est_ij - reference_j|| (`estimate_gaps`).

    None when the run recorded no estimates (``output.estimates``, or no links).
    """
    if not estimates.num_rows:
        return None
    return float(estimate_gaps(estimates, t, reference).max())


def broadcast_times(events: pa.Table, n_agents: int) -> list[np.ndarray]:
    """Sorted broadcast instants of each agent, index 0 for agent 1."""
    sent = events.filter(pc.equal(events.column("kind"), "broadcast"))
    return _by_agent(sent.column("t").to_numpy(), sent.column("agent").to_numpy(), n_agents)


def _by_agent(t: np.ndarray, agent: np.ndarray, n_agents: int) -> list[np.ndarray]:
    """`t` split by 1-based `agent` (1..n_agents), each part sorted: one sort for all agents."""
    keep = (agent >= 1) & (agent <= n_agents)
    t, agent = t[keep], agent[keep]
    order = np.lexsort((t, agent))
    counts = np.bincount(agent, minlength=n_agents + 1)[1:]
    return np.split(t[order], np.cumsum(counts)[:-1])


def event_summary(events: pa.Table, n_agents: int) -> tuple[dict, dict]:
    """Totals and per-agent counts: broadcasts sent, deliveries and drops at the receiver.

    When the broadcasts carry more than one message kind (``msg_kind``), totals and agents
    also count ``broadcasts_<kind>`` for each kind, in sorted order after ``broadcasts``.
    """
    # NOTE: the string columns are compared in Arrow, not as numpy arrays of Python strings
    # (one object per row, the largest temporary of a long run's summary).
    kind, msg_kind = events.column("kind"), events.column("msg_kind")
    agent = events.column("agent").to_numpy()
    sent = _equal(kind, "broadcast")
    kinds = sorted(pc.unique(msg_kind.filter(pa.array(sent))).to_pylist())
    # A single kind adds no entries, so single-kind summaries keep their shape.
    kinds = kinds if len(kinds) > 1 else []

    # NOTE: per-agent counts by one bincount per column, not one mask per agent (quadratic at
    # N = 1000); index 0 of each count collects agents outside 1..N, as the masks ignored them.
    valid = (agent >= 1) & (agent <= n_agents)
    slot = np.where(valid, agent, 0)

    def count(mask: np.ndarray) -> np.ndarray:
        return np.bincount(slot[mask], minlength=n_agents + 1)

    columns = {"broadcasts": sent} | {f"broadcasts_{k}": sent & _equal(msg_kind, k) for k in kinds}
    received = {k: _equal(kind, k) for k in ("deliver", "drop", "stale")}
    totals = {name: int(mask.sum()) for name, mask in columns.items()} | {
        name: int(received[k].sum())
        for name, k in (("deliveries", "deliver"), ("drops", "drop"), ("stale", "stale"))
    }
    per_agent = {name: count(mask) for name, mask in columns.items()}
    deliveries, drops = count(received["deliver"]), count(received["drop"])
    agents = {}
    # Inter-event times: gaps between consecutive broadcasts; [t0, t_1] is not counted.
    times = _by_agent(events.column("t").to_numpy()[sent], agent[sent], n_agents)
    for i, t in enumerate(times, start=1):
        iet = np.diff(t)
        agents[str(i)] = {name: int(c[i]) for name, c in per_agent.items()} | {
            "deliveries": int(deliveries[i]),
            "drops": int(drops[i]),
            "iet_min": float(iet.min()) if iet.size else None,
            "iet_mean": float(iet.mean()) if iet.size else None,
        }
    return totals, agents


def _equal(column: pa.ChunkedArray, value: str) -> np.ndarray:
    """Boolean mask (rows,) of the rows of a string `column` equal to `value`; a null is not."""
    return pc.fill_null(pc.equal(column, value), False).to_numpy()
