"""event_summary: totals and per-agent counts, per message kind where a run sends several."""

import pyarrow as pa

from etcsim.analysis.metrics import event_summary
from etcsim.engine import ChannelSpec, Outgoing, Reset, Topology
from tests.conftest import Ticker, run_behaviours

PAIR = Topology.from_edges([[1, 2]], directed=True)


def _events(rows):
    """An events table from (t, kind, agent, peer, msg_kind) rows."""
    t, kind, agent, peer, msg_kind = zip(*rows, strict=True)
    return pa.table(
        {
            "t": pa.array(t, pa.float64()),
            "kind": pa.array(kind, pa.string()),
            "agent": pa.array(agent, pa.int32()),
            "peer": pa.array(peer, pa.int32()),
            "seq": pa.array(range(len(t)), pa.int64()),
            "t_sent": pa.array(t, pa.float64()),
            "msg_kind": pa.array(msg_kind, pa.string()),
            "reason": pa.array([None] * len(t), pa.string()),
        }
    )


def test_one_message_kind_adds_no_per_kind_entries():
    """A single-kind run keeps today's summary keys exactly."""
    events = _events(
        [
            (0.1, "broadcast", 1, None, "state"),
            (0.2, "deliver", 2, 1, "state"),
            (0.3, "broadcast", 1, None, "state"),
            (0.3, "drop", 2, 1, "state"),
        ]
    )
    totals, agents = event_summary(events, 2)
    assert totals == {"broadcasts": 2, "deliveries": 1, "drops": 1, "stale": 0}
    assert list(agents["1"]) == ["broadcasts", "deliveries", "drops", "iet_min", "iet_mean"]
    assert agents["1"]["broadcasts"] == 2 and agents["2"]["deliveries"] == 1


def test_two_message_kinds_count_broadcasts_per_kind():
    """Totals and every agent get broadcasts_<kind> (zero included), sorted, after broadcasts."""
    events = _events(
        [
            (0.1, "broadcast", 1, None, "state"),
            (0.1, "broadcast", 1, None, "gamma"),
            (0.2, "deliver", 2, 1, "gamma"),
            (0.4, "broadcast", 1, None, "state"),
            (0.5, "broadcast", 2, None, "state"),
        ]
    )
    totals, agents = event_summary(events, 2)
    assert totals == {
        "broadcasts": 4,
        "broadcasts_gamma": 1,
        "broadcasts_state": 3,
        "deliveries": 1,
        "drops": 0,
        "stale": 0,
    }
    assert list(agents["2"])[:3] == ["broadcasts", "broadcasts_gamma", "broadcasts_state"]
    assert (agents["1"]["broadcasts_gamma"], agents["1"]["broadcasts_state"]) == (1, 2)
    assert (agents["2"]["broadcasts_gamma"], agents["2"]["broadcasts_state"]) == (0, 1)


class TwoKindTicker(Ticker):
    """A Ticker whose every tick sends one ``tick`` and, on even ticks, one ``even`` message."""

    def on_tick(self, t, z):
        self.ticks += 1
        out = [Outgoing("tick", z.copy(), 32)]
        if self.ticks % 2 == 0:
            out.append(Outgoing("even", z.copy(), 32))
        return Reset(z, tuple(out))


def test_a_simulated_two_kind_run_counts_each_kind():
    """Through the engine's trace: ticks at 0.1, ..., 0.9 s send 9 tick and 4 even messages."""
    sim = run_behaviours([TwoKindTicker(0, period=0.1), Ticker(1)], PAIR, ChannelSpec(), t_end=0.95)
    totals, agents = event_summary(sim.trace.events_table(), 2)
    assert agents["1"]["broadcasts"] == totals["broadcasts"] == 13
    assert (totals["broadcasts_even"], totals["broadcasts_tick"]) == (4, 9)
    assert totals["deliveries"] == 13
    assert (agents["2"]["broadcasts_even"], agents["2"]["broadcasts_tick"]) == (0, 0)
