"""The fast paths of issue 14 agree with the plain formulas they replace."""

from __future__ import annotations

import numpy as np
import pyarrow as pa
import pytest
import scipy.linalg

from etcsim.analysis.metrics import broadcast_times, disagreement, event_summary
from etcsim.consensus.agent import ConsensusAgent, ConsensusNetwork
from etcsim.consensus.model import AgentModel, ExpressionTerm, SineTerm
from etcsim.engine.topology import Topology
from etcsim.triggers import ConstantThreshold, ExpDecayThreshold, state_error


def ring_plus(n: int, seed: int) -> np.ndarray:
    """A directed ring plus random weighted in-edges: strongly connected, not balanced."""
    rng = np.random.default_rng(seed)
    adj = np.zeros((n, n))
    adj[(np.arange(n) + 1) % n, np.arange(n)] = 1.0
    extra = rng.random((n, n)) < 3.0 / n
    adj = np.where(extra, rng.uniform(0.5, 2.0, (n, n)), adj)
    np.fill_diagonal(adj, 0.0)
    return adj


@pytest.mark.parametrize("n", [2, 6, 40, 300])
def test_left_eigenvector_matches_the_null_space(n):
    """The linear solve gives the normalised null vector of L^T that the SVD gives."""
    topology = Topology(ring_plus(n, n))
    null = scipy.linalg.null_space(topology.laplacian().T)[:, 0]
    np.testing.assert_allclose(topology._left_eigenvector_solve(), null / null.sum(), rtol=1e-9)
    np.testing.assert_allclose(topology.left_eigenvector(), null / null.sum(), rtol=1e-9)


def test_the_linear_solve_declines_a_graph_that_is_not_strongly_connected():
    """Two separate rings of 40: no vector it can vouch for, so the SVD path raises."""
    ring = np.roll(np.eye(40), 1, axis=0)
    adj = np.block([[ring, np.zeros((40, 40))], [np.zeros((40, 40)), ring]])
    topology = Topology(adj)
    assert topology._left_eigenvector_solve() is None
    with pytest.raises(ValueError, match="dim null"):
        topology.left_eigenvector()


def test_left_eigenvector_refuses_a_graph_that_is_not_strongly_connected():
    """Two separate pairs: the SVD path names the dimension of the null space."""
    adj = np.array([[0, 1, 0, 0], [1, 0, 0, 0], [0, 0, 0, 1], [0, 0, 1, 0]], dtype=float)
    with pytest.raises(ValueError, match="dim null"):
        Topology(adj).left_eigenvector()
    with pytest.raises(ValueError, match="r_i <= 0"):
        Topology(np.array([[0, 1, 0], [0, 0, 0], [0, 1, 0]], dtype=float)).left_eigenvector()


def random_events(n_agents: int, rows: int, seed: int) -> pa.Table:
    rng = np.random.default_rng(seed)
    kind = rng.choice(["broadcast", "deliver", "drop", "stale"], rows)
    msg_kind = np.where(kind == "broadcast", rng.choice(["state", "plan"], rows), "state")
    return pa.table(
        {
            "t": np.round(rng.uniform(0.0, 10.0, rows), 2),
            "kind": kind,
            "agent": rng.integers(1, n_agents + 1, rows).astype(np.int32),
            "msg_kind": msg_kind,
        }
    )


def quadratic_summary(events: pa.Table, n_agents: int) -> tuple[dict, dict]:
    """The per-agent mask formulas that `event_summary` replaced."""
    kind = events.column("kind").to_numpy(zero_copy_only=False)
    agent = events.column("agent").to_numpy()
    msg_kind = events.column("msg_kind").to_numpy(zero_copy_only=False)
    t = events.column("t").to_numpy()
    sent = kind == "broadcast"
    kinds = sorted(set(msg_kind[sent]))
    kinds = kinds if len(kinds) > 1 else []

    def broadcasts(mask):
        counts = {"broadcasts": int(np.sum(sent & mask))}
        for k in kinds:
            counts[f"broadcasts_{k}"] = int(np.sum(sent & mask & (msg_kind == k)))
        return counts

    totals = broadcasts(np.ones(len(kind), dtype=bool)) | {
        name: int(np.sum(kind == k))
        for name, k in (("deliveries", "deliver"), ("drops", "drop"), ("stale", "stale"))
    }
    agents = {}
    for i in range(1, n_agents + 1):
        iet = np.diff(np.sort(t[sent & (agent == i)]))
        agents[str(i)] = broadcasts(agent == i) | {
            "deliveries": int(np.sum((kind == "deliver") & (agent == i))),
            "drops": int(np.sum((kind == "drop") & (agent == i))),
            "iet_min": float(iet.min()) if iet.size else None,
            "iet_mean": float(iet.mean()) if iet.size else None,
        }
    return totals, agents


@pytest.mark.parametrize(("n_agents", "rows"), [(1, 0), (5, 3), (7, 400), (60, 2000)])
def test_event_summary_matches_the_per_agent_masks(n_agents, rows):
    events = random_events(n_agents, rows, rows)
    assert event_summary(events, n_agents) == quadratic_summary(events, n_agents)
    t, kind, agent = (
        events.column(c).to_numpy(zero_copy_only=False) for c in ("t", "kind", "agent")
    )
    for i, got in enumerate(broadcast_times(events, n_agents), start=1):
        np.testing.assert_array_equal(got, np.sort(t[(kind == "broadcast") & (agent == i)]))


def test_disagreement_matches_the_sum_over_pairs():
    topology = Topology(ring_plus(30, 3))
    x = np.random.default_rng(3).normal(size=(11, 30, 2))
    pairs = topology.undirected_pairs()
    plain = sum(np.linalg.norm(x[:, i] - x[:, j], axis=-1) for i, j in pairs)
    np.testing.assert_allclose(disagreement(x, topology), plain, rtol=1e-12)


MODELS = {
    "sine": SineTerm(out_component=1, in_component=1, gain=0.7),
    "expression": ExpressionTerm(components=("sin(x2) + 0.1 * t", "x1 * x2")),
}


def per_copy_derivative(agent: ConsensusAgent, t: float, z: np.ndarray) -> np.ndarray:
    """The per-copy right-hand side the stacked one replaced."""
    model, n = agent.model, agent.n
    dz = np.zeros_like(z)
    dz[:n] = model.nominal(z[:n], t) + model.B @ agent.applied_control(z)
    dz[n : 2 * n] = model.nominal(z[n : 2 * n], t)
    for j in agent.senders:
        sl = agent._slot[j]
        dz[sl] = model.nominal(z[sl], t)
    return dz


@pytest.mark.parametrize("term", MODELS, ids=str)
@pytest.mark.parametrize("law", ["etc_a", "etc_b", "periodic"])
def test_stacked_derivative_matches_the_per_copy_one(term, law):
    model = AgentModel.from_spec([[0.0, 1.0], [-1.0, -0.2]], [[0.0], [1.0]], MODELS[term], 1.0)
    rng = np.random.default_rng(7)
    initial = rng.normal(size=(4, 2))
    agent = ConsensusAgent(
        1,
        initial,
        [0, 2, 3],
        [1.0, 0.5, 2.0],
        model,
        [[0.3, 0.8]],
        law,
        threshold=ConstantThreshold(value=0.2),
        period=0.1,
    )
    for t in (0.0, 0.37, 4.2):
        z = rng.normal(size=agent.z0.shape)
        # Bitwise: the event times of the shipped scenarios stay identical.
        np.testing.assert_array_equal(agent.derivative(t, z), per_copy_derivative(agent, t, z))
        if agent.triggers:
            assert agent.triggers[0].g(t, z) == float(state_error(z[:2], z[2:4], 0.2))
    network = ConsensusNetwork(initial, ring_plus(4, 1), model, [[0.3, 0.8]])
    z = rng.normal(size=8)
    plain = np.concatenate([model.nominal(xi, 1.0) for xi in z.reshape(4, 2)])
    np.testing.assert_array_equal(network.derivative(1.0, z), plain + network._coupling @ z)


@pytest.mark.parametrize("n", [1, 2, 3, 4, 6])
def test_scalar_trigger_is_bitwise_the_array_one(n):
    """`_g` at one instant equals `state_error` bit for bit, for a varying threshold too."""
    model = AgentModel.from_spec(np.eye(n), np.ones((n, 1)), MODELS["sine"], 1.0)
    rng = np.random.default_rng(n)
    threshold = ExpDecayThreshold(c0=1e-3, c1=5.0, c2=1.0)
    agent = ConsensusAgent(
        0,
        rng.normal(size=(3, n)),
        [1, 2],
        [1.0, 1.0],
        model,
        np.ones((1, n)),
        "etc_a",
        threshold=threshold,
    )
    for _ in range(200):
        z = rng.normal(size=agent.z0.shape) * rng.uniform(1e-3, 10.0)
        t = float(rng.uniform(0.0, 10.0))
        assert agent._g(t, z) == float(state_error(z[:n], z[n : 2 * n], threshold(t)))


def test_strong_connectivity_agrees_with_networkx():
    """The strong-component count (scipy csgraph) against networkx on random digraphs."""
    import networkx as nx

    rng = np.random.default_rng(7)
    verdicts = set()
    for _ in range(60):
        n = int(rng.integers(1, 9))
        adjacency = (rng.random((n, n)) < 0.3) * 1.0
        np.fill_diagonal(adjacency, 0.0)
        expected = nx.is_strongly_connected(
            nx.from_numpy_array(adjacency.T > 0, create_using=nx.DiGraph)
        )
        assert Topology(adjacency).is_strongly_connected() == expected
        verdicts.add(expected)
    assert verdicts == {True, False}
