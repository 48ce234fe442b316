"""The double-integrator plug-in: behaviour rules with numbers alone, then through etcsim.

Run with the plug-in installed (``pip install -e .`` in this folder, then ``pytest``).
"""

import math
from pathlib import Path

import numpy as np
import pytest
from etcsim_double_integrator import DoubleIntegratorAgent, closed_loop_poles, free_motion

from etcsim.analysis.metrics import broadcast_times
from etcsim.engine import ChannelSpec, MonitoringSpec, SeedTree, Simulation, SolverSpec, Topology
from etcsim.errors import ScenarioError
from etcsim.mechanisms import mechanism_entries
from etcsim.runner import simulate
from etcsim.scenario import load_scenario

SCENARIO = Path(__file__).resolve().parent.parent / "scenarios" / "double_integrator.yaml"
OPTIONS = {"kp": 1.0, "kv": 1.5, "sigma": 0.05, "eps": 0.01, "period": 0.1}


def _agent(agent, initial, senders, communication="etc", **options):
    weights = np.ones(len(senders))
    options = {**OPTIONS, **options}
    return DoubleIntegratorAgent(
        agent,
        np.array(initial, dtype=float),
        senders,
        weights,
        communication=communication,
        monitoring=MonitoringSpec(),
        **options,
    )


def test_free_motion_moves_the_position_by_the_velocity():
    np.testing.assert_array_equal(free_motion(np.array([1.0, -2.0, 0.5, 3.0]), 2.0), [2, 4, 0.5, 3])


def test_trigger_accepts_one_instant_or_many():
    """Rule 3: g(t, z) of shape (n,) and of shape (n, k) agree column by column."""
    agent = _agent(0, [[0.0, 0.0], [1.0, 0.5]], [1])
    z = np.random.default_rng(1).normal(size=(agent.z0.size, 5))
    (trigger,) = agent.triggers
    many = trigger.g(np.zeros(5), z)
    one = [trigger.g(0.0, z[:, k]) for k in range(5)]
    np.testing.assert_allclose(many, one, rtol=1e-15)


def test_a_broadcast_resets_the_replica_and_sends_the_state():
    agent = _agent(0, [[0.0, 0.0], [1.0, 0.5]], [1])
    z = agent.z0.copy()
    z[:2] = [0.3, -0.2]
    reset = agent.on_trigger(1.0, z, "relative")
    np.testing.assert_array_equal(reset.z[2:4], [0.3, -0.2])
    (out,) = reset.outbox
    np.testing.assert_array_equal(out.payload, [0.3, -0.2])
    assert reset.record["e_norm"] == pytest.approx(math.hypot(0.3, 0.2), rel=1e-15)


def test_first_event_time_is_analytic():
    """Agent 1 at rest at 0 hears agent 2 at rest at 1 (1-D); agent 2 hears no one.

    The input is then u = k_p, the error e = (-k_p t^2 / 2, -k_p t) and the threshold
    sigma + eps, so the first broadcast is at t^2 = 2 (sqrt(1 + c^2) - 1), c = (sigma + eps) / k_p.
    """
    initial = [[0.0, 0.0], [1.0, 0.0]]
    agents = [_agent(0, initial, [1], kp=2.0), _agent(1, initial, [])]
    topology = Topology.from_edges([[2, 1]], directed=True)
    sim = Simulation(agents, topology, ChannelSpec(), SolverSpec(), 0.2, SeedTree(0), 0.1)
    sim.run()
    first, second = broadcast_times(sim.trace.events_table(), 2)
    c = (OPTIONS["sigma"] + OPTIONS["eps"]) / 2.0
    assert first[0] == pytest.approx(math.sqrt(2 * (math.sqrt(1 + c * c) - 1)), abs=1e-10)
    assert second.size == 0


def test_poles_of_a_path_are_stable_for_positive_gains():
    """Ren and Atkins 2007: undirected and connected, any k_p, k_v > 0 reach consensus."""
    laplacian = Topology.from_edges([[1, 2], [2, 3]], directed=False).laplacian()
    assert closed_loop_poles(laplacian, 1.0, 0.1).real.max() < 0


def test_etcsim_finds_the_plug_in():
    (entry,) = [e for e in mechanism_entries() if e.name == "double_integrator"]
    assert entry.error is None and entry.origin == "etcsim-double-integrator 0.1.0"


def test_the_scenario_reaches_consensus():
    """From ||xi(0)|| = 11.5 to below 1 % of it in 20 s, with broadcasts and no violation."""
    run = simulate(load_scenario(SCENARIO))
    assert run.summary["totals"]["broadcasts"] > 0
    assert run.summary["totals"]["violations"] == 0
    assert run.summary["metrics"]["xi_norm_final"] < 0.115


def test_a_graph_that_is_not_strongly_connected_is_refused():
    overrides = ["graph.directed=true"]
    with pytest.raises(ScenarioError, match=r"graph: expected a strongly connected graph"):
        load_scenario(SCENARIO, [*overrides, "graph.edges=[[1, 2], [2, 3], [3, 4]]"])
