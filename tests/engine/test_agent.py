"""Engine semantics: inbox, stale policy, time guards, Zeno, determinism, topology changes."""

import math

import numpy as np
import pytest

from etcsim.engine import ChannelSpec, Topology
from etcsim.engine.channel import ConstantDelay, DistanceDelay, UniformDelay
from etcsim.engine.topology import GraphSpec
from etcsim.errors import SchedulingError, ZenoError
from tests.conftest import Ticker, run_behaviours

PAIR = Topology.from_edges([[1, 2]], directed=True)


def test_every_message_arriving_during_timeouts_is_applied():
    """Style C11: a receiver waiting on timeouts (its own ticks) loses no message."""
    sender = Ticker(0, period=0.013)
    receiver = Ticker(1, period=0.007)
    run_behaviours([sender, receiver], PAIR, ChannelSpec(delay=ConstantDelay(value=0.003)))
    assert sender.ticks == math.floor(1.0 / 0.013)
    assert [seq for _, _, seq in receiver.applied] == list(range(1, sender.ticks + 1))
    for t, _, seq in receiver.applied:
        assert t == pytest.approx(seq * 0.013 + 0.003, abs=1e-12)


def _out_of_order(policy):
    sender, receiver = Ticker(0, period=0.05), Ticker(1)
    spec = ChannelSpec(delay=UniformDelay(low=0.0, high=0.3), policy=policy)
    sim = run_behaviours([sender, receiver], PAIR, spec, t_end=5.0, seed=3)
    return sim, [seq for _, _, seq in receiver.applied]


def test_apply_newest_discards_older_messages():
    sim, applied = _out_of_order("apply_newest")
    events = sim.trace.events_table().to_pydict()
    n_stale = events["kind"].count("stale")
    n_deliver = events["kind"].count("deliver")
    assert n_stale > 10
    assert applied == sorted(applied) and len(set(applied)) == len(applied)
    assert len(applied) + n_stale == n_deliver


def test_apply_all_applies_in_arrival_order():
    sim, applied = _out_of_order("apply_all")
    assert "stale" not in sim.trace.events_table().to_pydict()["kind"]
    assert len(applied) == sim.trace.events_table().to_pydict()["kind"].count("deliver")
    assert applied != sorted(applied)


def test_tick_scheduled_into_the_past_raises():
    ticker = Ticker(0, tick_after=lambda after: 0.5 if after < 0.5 else after)
    with pytest.raises(SchedulingError, match=r"agent 1: next tick at t=0.5 s is not after"):
        run_behaviours([ticker, Ticker(1)], PAIR, ChannelSpec())


def test_delay_until_refuses_the_past():
    sim = run_behaviours([Ticker(0), Ticker(1)], PAIR, ChannelSpec(), t_end=1.0)
    with pytest.raises(SchedulingError, match=r"agent 2 asked to schedule at t=0.5 s, before now"):
        sim.delay_until(0.5, 1)


def test_zeno_trigger_stops_the_run_naming_agent_time_and_value():
    with pytest.raises(ZenoError) as info:
        run_behaviours(
            [Ticker(0), Ticker(1, always_fire=True)], PAIR, ChannelSpec(), zeno_max_refires=5
        )
    err = info.value
    assert (err.agent, err.t, err.trigger, err.value) == (2, 0.0, "always", 1.0)
    assert str(err).startswith("error: zeno: agent 2 fired trigger 'always' 6 times at t=0 s")


def test_same_seed_same_bytes_other_seed_other_events(tmp_path):
    def events(seed):
        spec = ChannelSpec(delay=UniformDelay(low=0.0, high=0.2))
        ring = Topology.from_edges([[1, 2], [2, 3], [3, 1]], directed=True)
        sim = run_behaviours(
            [Ticker(i, period=0.05 + 0.01 * i) for i in range(3)], ring, spec, t_end=3.0, seed=seed
        )
        return sim.trace.events_table()

    a, b, c = events(1), events(1), events(2)
    assert a.equals(b)
    assert not a.equals(c)


def test_topology_change_redirects_broadcasts():
    """From t = 0.5 the sender's out-neighbour changes from agent 2 to agent 3."""
    from etcsim.engine import SeedTree, Simulation, SolverSpec

    before = Topology.from_edges([[1, 2]], nodes=3, directed=True)
    after = Topology.from_edges([[1, 3]], nodes=3, directed=True)
    agents = [Ticker(0, period=0.1), Ticker(1), Ticker(2)]
    sim = Simulation(
        agents,
        before,
        ChannelSpec(),
        SolverSpec(),
        1.0,
        SeedTree(0),
        0.1,
        topology_events=[(0.5, after)],
    )
    sim.run()
    assert [round(t, 9) for t, _, _ in agents[1].applied] == [0.1, 0.2, 0.3, 0.4]
    assert [round(t, 9) for t, _, _ in agents[2].applied] == [0.5, 0.6, 0.7, 0.8, 0.9, 1.0]


def test_distance_delay_uses_positions_at_send_time():
    """Agent 1 sits at x = 0, agent 2 moves at 10 m/s; delay = |x_2(t_sent)| / 100."""
    sender, receiver = Ticker(0, period=0.25), Ticker(1, rate=10.0)
    sim = run_behaviours([sender, receiver], PAIR, ChannelSpec(delay=DistanceDelay(speed=100.0)))
    for t, _, seq in receiver.applied:
        t_sent = 0.25 * seq
        assert t == pytest.approx(t_sent + 10.0 * t_sent / 100.0, abs=1e-12)
    assert len(receiver.applied) == 3
    assert sim.trace.counters["segments"] > 0


@pytest.mark.parametrize(
    "spec",
    [
        GraphSpec(adjacency=((0, 1, 0), (0, 0, 1), (1, 0, 0))),
        GraphSpec(edges=((2, 1), (3, 2), (1, 3)), directed=True),
        GraphSpec(generator="cycle_graph", params={"n": 3}, directed=True),
    ],
    ids=["adjacency", "edges", "networkx"],
)
def test_three_ways_to_the_same_ring(spec):
    """Row i of the adjacency lists the senders i hears: the ring 1 <- 2 <- 3 <- 1 (or reverse)."""
    topo = Topology.from_spec(spec)
    assert topo.is_strongly_connected() and topo.is_balanced()
    np.testing.assert_allclose(topo.left_eigenvector(), [1 / 3] * 3)
    assert sorted(int(topo.out_neighbours(i)[0]) for i in range(3)) == [0, 1, 2]


def test_unbalanced_left_eigenvector():
    """Spec 02 §9 item 1: Adj = [[0,1,0],[0,0,1],[2,1,0]] gives r = (1/3, 1/2, 1/6)."""
    topo = Topology(np.array([[0, 1, 0], [0, 0, 1], [2, 1, 0]], dtype=float))
    np.testing.assert_allclose(topo.left_eigenvector(), [1 / 3, 1 / 2, 1 / 6], atol=1e-12)
    assert not topo.is_balanced()


def test_path_is_not_strongly_connected_when_directed():
    assert not Topology.from_edges([[1, 2], [2, 3]], directed=True).is_strongly_connected()
