"""The shared medium in the engine (spec 07 §1, §4-§6, §9.1): TDMA hand traces, half duplex
after a guard violation, validation, determinism, range-dependent loss, and no change at all
without a MAC."""

from __future__ import annotations

import dataclasses
import json
import math
from bisect import bisect_left, bisect_right

import numpy as np
import pytest

from etcsim.engine import (
    ChannelSpec,
    Outgoing,
    Reset,
    SeedTree,
    Simulation,
    SolverSpec,
    Topology,
)
from etcsim.engine.channel import (
    BernoulliLoss,
    ConstantDelay,
    DistanceDelay,
    LinkSpec,
    UniformDelay,
)
from etcsim.engine.network import delay_bounds, network_problems
from etcsim.errors import ScenarioError, ScenarioWarning, SchedulingError
from etcsim.network.acoustic import AcousticSpec
from etcsim.network.mac import TdmaSpec
from etcsim.network.phy import PROFILES, PhySpec
from etcsim.network.queue import QueueSpec
from etcsim.network.range_table import RangeTableLoss
from etcsim.network.sizes import MessageSpec
from etcsim.network.summary import network_summary
from etcsim.results import write_run
from etcsim.runner import simulate
from etcsim.scenario import dump_scenario
from etcsim.sweeps.grid import SweepPoint
from etcsim.sweeps.runner import summary_table
from tests.conftest import Ticker, scenario
from tests.network.hand_traces import net_tdma_1, net_tdma_1_rows

EIGHT = ["t", "kind", "agent", "peer", "seq", "t_sent", "msg_kind", "reason"]
LINE = [(0.0, 0.0), (750.0, 0.0), (1500.0, 0.0)]  # tau_12 = tau_23 = 0.5 s, tau_13 = 1.0 s
TRIANGLE = Topology.from_edges([[1, 2], [2, 3], [1, 3]], directed=False)
TDMA_1 = TdmaSpec(slot=4.0, guard=1.0, schedule=(1, 2, 3))
PHY_1 = PhySpec(bit_rate=100.0, preamble=0.5, range_max=1500.0)  # 200 bits: T_air = 2.5 s
SENDS_1 = [[0.0, 1.0], [3.0, 4.2], [2.0, 5.0]]


class Scripted(Ticker):
    """Sends one message of `kind` at each instant of `times` (a tick); sits at `position`."""

    def __init__(self, agent, times, position, kind="data", size_bits=0):
        super().__init__(agent)
        self.times = sorted(times)
        self.kind, self.size_bits = kind, size_bits
        self._position = np.asarray(position, dtype=float)
        self._first = True

    def next_tick(self, after):
        # The first call (at the start) may answer the start instant itself; later calls
        # come at a tick and ask for the next one.
        first, self._first = self._first, False
        k = (bisect_left if first else bisect_right)(self.times, after)
        return self.times[k] if k < len(self.times) else math.inf

    def on_tick(self, t, z):
        return Reset(z, (Outgoing(self.kind, np.array([t]), self.size_bits),))

    def position(self, z):
        return self._position


def run_line(
    sends,
    mac=TDMA_1,
    phy=PHY_1,
    t_end=20.0,
    seed=0,
    positions=LINE,
    topology=TRIANGLE,
    messages=None,
    **channel,
):
    """NET-TDMA-1's set-up (spec 07 §9.1) with the given send instants per agent."""
    spec = ChannelSpec(
        delay=channel.pop("delay", DistanceDelay(speed=1500.0)),
        mac=mac,
        phy=phy,
        sizes=channel.pop("sizes", {"data": 200}),
        **channel,
    )
    behaviours = [Scripted(i, sends[i], positions[i]) for i in range(len(sends))]
    sim = Simulation(
        behaviours, topology, spec, SolverSpec(), t_end, SeedTree(seed), 0.1, messages=messages
    )
    sim.run()
    return sim


def rows(sim, kinds=None):
    """The event rows as dicts, optionally of some kinds only."""
    out = sim.trace.events_table().to_pylist()
    return [r for r in out if kinds is None or r["kind"] in kinds]


def _key(row):
    return (round(row["t"], 6), row["kind"], row["agent"], row["peer"] or 0, row["seq"])


def assert_rows_match(got, expected, columns):
    """Same rows (as multisets, ordered by time, kind and ids), floats to 1e-9 s."""
    got, expected = sorted(got, key=_key), sorted(expected, key=_key)
    assert len(got) == len(expected)
    for g, e in zip(got, expected, strict=True):
        for c in columns:
            if isinstance(e[c], float):
                assert g[c] == pytest.approx(e[c], abs=1e-9), (c, g, e)
            else:
                assert g[c] == e[c], (c, g, e)


def same(got, expected) -> bool:
    """Sequences of tuples equal, their floats to 1e-9."""
    if len(got) != len(expected):
        return False
    for g, e in zip(got, expected, strict=True):
        if isinstance(e, tuple):
            if not same(g, e):
                return False
        elif isinstance(e, float):
            if g != pytest.approx(e, abs=1e-9):
                return False
        elif g != e:
            return False
    return True


def assert_close(a, b, path=""):
    """Nested dicts of numbers equal to 1e-9 (relative), None and strings exactly."""
    if isinstance(a, dict):
        assert a.keys() == b.keys(), path
        for k in a:
            assert_close(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, float) and isinstance(b, int | float):
        assert a == pytest.approx(b, rel=1e-9, abs=1e-12), path
    else:
        assert a == b, path


# --- NET-TDMA-1..4 -------------------------------------------------------------------------


def test_net_tdma_1_the_hand_trace_row_for_row():
    """NET-TDMA-1: every row of §9.1's table (broadcasts as enqueues, one superseded, five
    transmissions, ten deliveries), to 1e-9 s; the enqueue at a slot start is sent in it (M7),
    the burst continuation that does not fit waits for the next slot."""
    sim = run_line(SENDS_1)
    columns = [*EIGHT, "t_tx", "bits", "queue"]
    assert_rows_match(rows(sim), net_tdma_1_rows(), columns)
    assert sim.trace.events_table().column_names == [*columns, "t_rx_end"]
    for r in rows(sim, {"deliver"}):
        assert r["t_rx_end"] == pytest.approx(r["t"], abs=1e-12)  # no decode time
    # The receivers applied what was delivered, in seq order (nothing stale).
    applied = [(src, seq) for b in sim.agents[0].behaviour.applied for _, src, seq in [b]]
    assert applied == [(1, 1), (2, 2), (1, 2)]


def test_net_tdma_1_network_block_is_network_summary_of_the_hand_trace():
    """The run's ``network`` block equals `network_summary` of the hand-written rows: queue
    waits mean 5.36 and max 11.8, staleness max 14.8 <= 15.5 = 12 + 2.5 + 1.0, utilisation
    0.625, slot utilisation 5/6, 5/6, 2.5/3."""
    declared = {"data": MessageSpec(numbers=4)}  # channel.sizes makes it 200 bits
    sim = run_line(SENDS_1, messages=declared)
    block = sim.medium.summary(sim.trace.events_table())
    spec = sim.medium.spec
    expected = network_summary(
        net_tdma_1(), 20.0, 3, TDMA_1, PHY_1, spec.energy, kinds={"data": 200}, delay_bound=15.5
    )
    assert_close(block, expected)
    totals = block["totals"]
    assert totals["queue_wait_mean"] == pytest.approx(5.36)
    assert totals["queue_wait_max"] == pytest.approx(11.8)
    assert totals["staleness_max"] == pytest.approx(14.8) and block["delay_bound"] == 15.5
    assert totals["utilisation"] == pytest.approx(0.625)
    slots = [block["agents"][str(i)]["slot_utilisation"] for i in (1, 2, 3)]
    assert slots == pytest.approx([5 / 6, 5 / 6, 2.5 / 3])


def test_net_tdma_2_slot_start_waits_for_the_slot_anytime_sends_at_once():
    """NET-TDMA-2: agent 2 sends only at 4.3, inside its window [4, 7]: slot_start sends it at
    16.0 (deliveries 19.0, 19.0); anytime at 4.3, as 4.3 + 2.5 <= 7 (deliveries 7.3, 7.3)."""
    sends = [[0.0, 1.0], [4.3], [2.0, 5.0]]
    for send, t_tx in (("slot_start", 16.0), ("anytime", 4.3)):
        sim = run_line(sends, mac=dataclasses.replace(TDMA_1, send=send))
        starts = [r["t"] for r in rows(sim, {"tx_start"}) if r["agent"] == 2]
        assert starts == pytest.approx([t_tx], abs=1e-9), send
        got = [r["t"] for r in rows(sim, {"deliver"}) if r["peer"] == 2]
        assert got == pytest.approx([t_tx + 3.0, t_tx + 3.0], abs=1e-9), send
        # The others are as in NET-TDMA-1.
        others = sorted(r["t"] for r in rows(sim, {"tx_start"}) if r["agent"] != 2)
        assert others == pytest.approx([0.0, 8.0, 12.0], abs=1e-9)


TDMA_3 = TdmaSpec(slot=3.0, guard=0.5, schedule=(1, 3, 2))


def test_net_tdma_3_validation_refuses_the_guard():
    """NET-TDMA-3: g = 0.5 < tau_max = range_max / speed = 1.0 s is a violation."""
    spec = ChannelSpec(delay=DistanceDelay(speed=1500.0), mac=TDMA_3, phy=PHY_1)
    assert delay_bounds(spec) == (0.0, 1.0, "range_max / speed")
    errors, violations = network_problems(spec, 3, {0, 1, 2}, {}, True, "traffic")
    assert errors == []
    assert violations == [
        (
            "channel.mac.guard",
            "expected guard >= the largest propagation delay 1.0 s (range_max / speed), found 0.5",
        )
    ]


def test_net_tdma_3_with_warn_the_overlap_is_a_half_duplex_drop():
    """NET-TDMA-3: agent 1 on the air over [0, 2.5) reaches agent 3 until 3.5; agent 3
    transmits from 3.0 in its slot: a half_duplex drop at agent 3 at t = 3.5, nothing else
    lost (agent 3's message reaches agent 1 over [4.0, 6.5))."""
    sim = run_line([[0.0], [], [0.1]], mac=dataclasses.replace(TDMA_3, on_violation="warn"))
    drops = rows(sim, {"drop"})
    assert [(r["agent"], r["peer"], r["reason"]) for r in drops] == [(3, 1, "half_duplex")]
    assert drops[0]["t"] == pytest.approx(3.5) and drops[0]["t_tx"] == 0.0
    assert drops[0]["t_rx_end"] == pytest.approx(3.5)
    assert [r["t"] for r in rows(sim, {"tx_start"})] == pytest.approx([0.0, 3.0])
    delivered = {(r["agent"], r["peer"]): r["t"] for r in rows(sim, {"deliver"})}
    assert delivered == pytest.approx({(2, 1): 3.0, (1, 3): 6.5, (2, 3): 6.0})


def _rendezvous(*overrides, **kwargs):
    return scenario("rendezvous", *overrides, **kwargs)


GUARD = (
    "channel.mac={model: tdma, slot: 3.0, guard: 0.5, schedule: [1, 2, 3, 4]}",
    "channel.phy={bit_rate: 100.0, range_max: 1500.0}",
    "channel.delay={model: distance, speed: 1500.0}",
)


def test_net_tdma_3_the_loader_refuses_or_warns_in_one_line():
    """The guard rule at validation: an error naming channel.mac.guard, or with
    ``on_violation: warn`` one ScenarioWarning with the same words, and the scenario loads."""
    with pytest.raises(ScenarioError, match=r"channel\.mac\.guard: expected guard >= the larg"):
        _rendezvous(*GUARD)
    with pytest.warns(ScenarioWarning, match=r"channel\.mac\.guard: expected guard >= ") as w:
        loaded = _rendezvous(*GUARD, "channel.mac.on_violation=warn")
    assert len(w) == 1 and loaded.channel.mac.on_violation == "warn"


def test_net_tdma_4_a_slot_too_short_names_the_minimum_slot():
    """NET-TDMA-4: FSK80 (T_air = 3.5 s for any message up to 256 bits) in a 3.8 s slot with a
    0.4 s guard: refused, naming the minimum slot 3.9 s; at validation for a kind it knows
    (channel.sizes), at run time for an undeclared one (exit status 1)."""
    mac = TdmaSpec(slot=3.8, guard=0.4, schedule=(1, 2, 3))
    spec = ChannelSpec(mac=mac, phy=PROFILES["fsk80"], sizes={"gamma": 96})
    errors, _ = network_problems(spec, 3, {0, 1, 2}, {}, False, "coordination")
    assert errors == [
        (
            "channel.mac.slot",
            "expected every message to fit slot - guard = 3.4 s, found 'gamma' needs 3.5 s "
            "(a slot of at least 3.9 s)",
        )
    ]
    with pytest.raises(ScenarioError, match=r"channel\.mac\.slot: .*a slot of at least 3\.9 s"):
        _rendezvous(
            "channel.mac={model: tdma, slot: 3.8, guard: 0.4, schedule: [1, 2, 3, 4]}",
            "channel.phy={bit_rate: 80.0, preamble: 0.3, frame: {max_payload_bits: 256, "
            "min_bits: 256, max_frames: 1}}",
            "channel.sizes={state: 96}",
        )
    with pytest.raises(SchedulingError, match=r"agent 1 sent 'data' .*a slot of at least 3\.9 s"):
        run_line([[0.0], [], []], mac=mac, phy=PROFILES["fsk80"], delay=ConstantDelay(), sizes={})


# --- the medium's other rules ----------------------------------------------------------------


def test_out_of_range_receivers_get_a_range_drop_and_draw_nothing():
    """M6 rule 1: a logical receiver beyond range_max gets a ``range`` drop at t_tx, with no
    reception interval; the others are served as usual."""
    phy = dataclasses.replace(PHY_1, range_max=1000.0)
    sim = run_line([[0.0], [], []], phy=phy, t_end=5.0)
    (drop,) = rows(sim, {"drop"})
    assert (drop["agent"], drop["reason"], drop["t"], drop["t_rx_end"]) == (3, "range", 0.0, None)
    assert [(r["agent"], r["t"]) for r in rows(sim, {"deliver"})] == [(2, 3.0)]


def test_a_loss_model_drop_is_written_at_t_tx_and_still_occupies_the_air():
    """M6 rule 2 (TrueTime: a lost message consumes bandwidth): link 1 -> 2 losing every
    message drops it at t_tx = 0 with its reception end b_j = 3.5 in t_rx_end, and the lost
    signal [1.0, 3.5) still destroys agent 3's [3.333, 5.833) at agent 2 (guard violated)."""
    sim = run_line(
        [[0.0], [], [0.0]],
        mac=TdmaSpec(slot=3.0, guard=0.0, schedule=(1, 3), on_violation="warn"),
        phy=PhySpec(bit_rate=100.0, preamble=0.5),
        topology=Topology.from_edges([[1, 2], [3, 2]], directed=True),
        positions=[(0.0, 0.0), (1500.0, 0.0), (2000.0, 0.0)],
        links=(LinkSpec(src=1, dst=2, loss=BernoulliLoss(p=1.0)),),
        t_end=10.0,
    )
    drops = [(r["agent"], r["peer"], r["reason"], r["t"], r["t_rx_end"]) for r in rows(sim)
             if r["kind"] == "drop"]  # fmt: skip
    end = 3.0 + 1 / 3 + 2.5
    assert same(drops, [(2, 1, "bernoulli", 0.0, 3.5), (2, 3, "collision", end, end)]), drops
    assert rows(sim, {"deliver"}) == []


@pytest.mark.parametrize(
    ("c", "at_r"),
    [
        # R gets A's [0.5, 1.5) and C's [1.5, 2.5): touching intervals, both delivered.
        (750.0, [("deliver", 1, 1.5), ("deliver", 3, 2.5)]),
        # C nearer: [1.1667, 2.1667) overlaps A's at R only; at A, C's arrives intact.
        (250.0, [("drop", 1, 1.5), ("drop", 3, 1 + 1 / 6 + 1)]),
    ],
    ids=["touching", "overlapping"],
)
def test_collisions_are_shifted_by_each_links_propagation(c, at_r):
    """M2, M3 (NET-COL in TDMA): A (-750, 0) sends over [0, 1), C (c, 0) over [1, 2) (its
    slot, a zero guard: a violation); receptions overlapping at R both collide, touching ones
    do not; C loses A's (half duplex) while A receives C's, whatever happens at R."""
    sim = run_line(
        [[0.0], [], [0.0]],
        mac=TdmaSpec(slot=1.0, guard=0.0, schedule=(1, 3), on_violation="warn"),
        phy=PhySpec(bit_rate=100.0),
        sizes={"data": 100},
        positions=[(-750.0, 0.0), (0.0, 0.0), (c, 0.0)],
        topology=Topology.from_edges([[1, 2], [3, 2], [1, 3], [3, 1]], directed=True),
        t_end=10.0,
    )
    outcome = {(r["agent"], r["peer"]): (r["kind"], r["reason"], r["t"]) for r in rows(sim)
               if r["kind"] in ("deliver", "drop")}  # fmt: skip
    got_r = [(outcome[(2, p)][0], p, outcome[(2, p)][2]) for p in (1, 3)]
    assert same(got_r, at_r), got_r
    assert all(outcome[(2, p)][1] in (None, "collision") for p in (1, 3))
    kind, reason, _ = outcome[(3, 1)]
    assert (kind, reason) == ("drop", "half_duplex")
    assert same(outcome[(1, 3)], ("deliver", None, 1.0 + (750.0 + c) / 1500 + 1.0))


@pytest.mark.parametrize(
    ("queue", "lost", "starts"),
    [
        # max_age 5: (1, 2) of 1.0 is 11 s old at agent 1's slot at 12, (2, 2) of 4.2 at 16.
        (QueueSpec(max_age=5.0), [("superseded", 3, 1, 5.0, "by 2", 1),
                                  ("mac_drop", 1, 2, 12.0, "expired", 0),
                                  ("mac_drop", 2, 2, 16.0, "expired", 0)], [0.0, 4.0, 8.0]),
        # fifo, one place: agent 3's second message (5.0) finds its first one waiting.
        (QueueSpec(policy="fifo", capacity=1), [("overflow", 3, 2, 5.0, "drop_new", 1)],
         [0.0, 4.0, 8.0, 12.0, 16.0]),
    ],
    ids=["expired", "overflow"],
)  # fmt: skip
def test_the_queue_rows_of_the_mac(queue, lost, starts):
    """§6.1, §6.2 in the engine: a head older than max_age when its slot comes is a mac_drop
    (reason expired) and the next one is considered; an enqueue beyond capacity an overflow
    row; each with the sender's queue length after it."""
    sim = run_line(SENDS_1, queue=queue)
    got = [(r["kind"], r["agent"], r["seq"], r["t"], r["reason"], r["queue"])
           for r in rows(sim, {"mac_drop", "overflow", "superseded"})]  # fmt: skip
    assert same(got, lost), got
    assert same([r["t"] for r in rows(sim, {"tx_start"})], starts)


@pytest.mark.parametrize("capture", [None, 10.0], ids=["no_capture", "capture_10dB"])
def test_capture_lets_the_stronger_of_two_overlapping_receptions_through(capture):
    """M4 (NET-CAP-1's levels in TDMA): at R, A's signal from 1000 m [0.667, 2.667) and C's
    from 100 m [2.067, 4.067) overlap (C's slot at 2.0, a zero guard); RL_C - RL_A = 20.49 dB.
    Without capture both collide; with ``capture: 10`` C's is delivered, A's still lost."""
    acoustic = AcousticSpec(frequency=25.0, bandwidth=5000.0, source_level=185.0)
    sim = run_line(
        [[0.0], [], [0.0]],
        mac=TdmaSpec(slot=2.0, guard=0.0, schedule=(1, 3), on_violation="warn"),
        phy=PhySpec(bit_rate=100.0, acoustic=acoustic, capture=capture),  # 200 bits: 2.0 s
        positions=[(-1000.0, 0.0), (0.0, 0.0), (100.0, 0.0)],
        topology=Topology.from_edges([[1, 2], [3, 2]], directed=True),
        t_end=10.0,
    )
    got = [(r["kind"], r["peer"], r["reason"], r["t"]) for r in rows(sim, {"deliver", "drop"})]
    a_end, c_end = 2.0 + 1000 / 1500, 4.0 + 100 / 1500
    if capture is None:
        assert same(got, [("drop", 1, "collision", a_end), ("drop", 3, "collision", c_end)]), got
    else:
        assert same(got, [("drop", 1, "collision", a_end), ("deliver", 3, None, c_end)]), got


def test_carrier_sense_sees_only_what_has_reached_the_node():
    """M5: busy while transmitting or while a signal arrives (a <= t < b); the idle instant is
    the latest end of those signals."""
    sim = run_line([[0.0], [], []], t_end=1.2)  # agent 1 on the air over [0, 2.5)
    medium = sim.medium
    assert medium.busy(0, 1.2) and medium.idle_instant(0, 1.2) == pytest.approx(2.5)
    assert medium.busy(1, 1.2) and medium.idle_instant(1, 1.2) == pytest.approx(3.0)
    assert medium.busy(2, 1.0) and not medium.busy(2, 0.99)  # reaches agent 3 at 1.0
    assert medium.idle_instant(2, 0.5) == 0.5 and not medium.busy(1, 3.0)


def test_decode_time_delays_the_delivery_not_the_decision():
    """§3.2: a reception decided at b_j is delivered at b_j + decode_time."""
    sim = run_line([[0.0], [], []], phy=dataclasses.replace(PHY_1, decode_time=0.25), t_end=5.0)
    got = [(r["agent"], r["t"], r["t_rx_end"]) for r in rows(sim, {"deliver"})]
    assert same(got, [(2, 3.25, 3.0), (3, 3.75, 3.5)]), got


def test_net_det_1_same_seed_identical_events():
    """NET-DET-1: random propagation delays and losses on the link streams, a guard violation
    simulated: the same seed gives the same events, another seed others."""
    kwargs = dict(
        mac=TdmaSpec(slot=3.0, guard=0.2, schedule=(1, 2, 3), on_violation="warn"),
        delay=UniformDelay(low=0.0, high=1.0),
        loss=BernoulliLoss(p=0.3),
        t_end=60.0,
    )
    sends = [list(np.arange(0.0, 60.0, 1.3)), list(np.arange(0.2, 60.0, 0.7)), [5.0, 33.0]]
    a = run_line(sends, seed=7, **kwargs).trace.events_table()
    b = run_line(sends, seed=7, **kwargs).trace.events_table()
    c = run_line(sends, seed=8, **kwargs).trace.events_table()
    assert a.equals(b) and not a.equals(c)
    kinds = a.column("kind").to_pylist()
    assert "deliver" in kinds and "bernoulli" in a.column("reason").to_pylist()


# --- range_table without a MAC ---------------------------------------------------------------


def test_net_rt_2_range_table_without_a_mac_loses_p_of_d_at_the_send_instant():
    """NET-RT-2 (§7.1, §1.6): without a MAC, 20 000 messages over a 500 m link are lost with
    P(500) = 0.292633 of the Mission 2012 preset (5 sigma: 0.016), drawn at the send instant
    with the distance at the send instant; the events keep their eight columns."""
    n = 20_000
    spec = ChannelSpec(loss=RangeTableLoss(preset="mission2012"))
    behaviours = [Scripted(0, np.arange(1, n + 1) * 0.001, (0.0, 0.0)), Scripted(1, [], (500.0, 0))]
    pair = Topology.from_edges([[1, 2]], directed=True)
    sim = Simulation(behaviours, pair, spec, SolverSpec(), n * 0.001, SeedTree(3), 10.0)
    events = sim.run().events_table()
    assert events.column_names == EIGHT
    kind = np.array(events.column("kind").to_pylist())
    drops = events.filter(events.column("kind").to_numpy(zero_copy_only=False) == "drop")
    assert set(drops.column("reason").to_pylist()) == {"range_table"}
    assert drops.column("t").to_pylist() == drops.column("t_sent").to_pylist()
    assert np.sum(kind == "drop") / n == pytest.approx(0.292633, abs=0.016)


def test_range_table_and_acoustic_losses_are_checked_at_validation():
    """§13: range_table needs positions; acoustic needs a MAC and phy.acoustic."""
    spec = ChannelSpec(loss=RangeTableLoss(preset="mission2012"))
    errors, _ = network_problems(spec, 5, (), {}, False, "coordination")
    assert errors == [
        (
            "channel.loss",
            "expected a model with positions for range_table, found model 'coordination' has none",
        )
    ]
    with pytest.raises(ScenarioError, match=r"channel\.loss: expected channel\.mac for the aco"):
        _rendezvous("channel.loss={model: acoustic, modulation: bpsk}")
    with pytest.raises(ScenarioError, match=r"channel\.loss: expected channel\.phy\.acoustic"):
        _rendezvous(
            "channel.loss={model: acoustic, modulation: bpsk}",
            "channel.mac={model: tdma, slot: 1.0, schedule: [1, 2, 3, 4]}",
            "channel.phy.bit_rate=1000",
        )


# --- NET-BC-1..3: nothing changes without a MAC ----------------------------------------------

NETWORK_SET = (
    "channel.mac={model: none}",
    "channel.phy={bit_rate: 80.0, preamble: 0.3, range_max: 150.0, decode_time: 0.1}",
    "channel.encoding={bits_per_number: 16, header_bits: 32}",
    "channel.sizes={state: 200}",
    "channel.queue={policy: fifo, capacity: 3, overflow: drop_oldest, max_age: 5.0}",
    "channel.energy={tx_power: 10.0, rx_power: 1.0, idle_power: 0.1}",
    "output.network_window=[0.0, 5.0]",
)


@pytest.fixture(scope="module")
def plain():
    return simulate(_rendezvous())


def test_net_bc_1_without_a_mac_the_run_is_todays(plain):
    """NET-BC-1: no network block, today's eight event columns and kinds; the shipped
    goldens (tests/golden) pin the rest."""
    assert plain.events.column_names == EIGHT
    assert set(plain.events.column("kind").to_pylist()) <= {"broadcast", "deliver", "drop", "stale"}
    assert "network" not in plain.summary


def test_net_bc_2_mac_none_with_every_network_key_set_is_the_same_run(plain):
    """NET-BC-2: ``mac: {model: none}`` with every other network key set: the same events,
    signals, records, estimates and summary as no network key at all."""
    inert = simulate(_rendezvous(*NETWORK_SET))
    for name in ("events", "signals", "records", "estimates"):
        assert getattr(inert, name).equals(getattr(plain, name)), name
    assert json.dumps(inert.summary) == json.dumps(plain.summary)


def test_net_bc_3_the_resolved_scenario_prints_no_network_key_without_a_mac():
    """NET-BC-3: without channel.mac the resolved text has none of the network keys (today's
    text); they appear with a MAC, or when set, and every text loads back equal."""
    text = dump_scenario(_rendezvous())
    for key in ("mac:", "phy:", "encoding:", "sizes:", "queue:", "energy:", "network_window"):
        assert key not in text, key
    assert "channel:\n  delay: {model: constant, value: 0.0}\n  loss: {model: none}\n" in text
    for overrides in (NETWORK_SET, GUARD[:1] + ("channel.phy.bit_rate=1000",)):
        loaded = _rendezvous(*overrides)
        text = dump_scenario(loaded)
        assert "mac:" in text and "energy:" in text
        from etcsim.scenario.loader import load_yaml, parse_scenario

        assert parse_scenario(load_yaml(text, "x.yaml"), "x.yaml") == loaded


# --- the run, its folder and the sweep table -------------------------------------------------

RENDEZVOUS_TDMA = (
    "channel.mac={model: tdma, slot: 1.0, guard: 0.1, schedule: [1, 2, 3, 4]}",
    "channel.phy.bit_rate=1000",
)


def test_a_run_with_a_mac_has_its_network_block_rows_and_timeline(tmp_run):
    """With a MAC: the events gain t_tx, bits, queue and t_rx_end; the summary its network
    block; ``--plot`` draws figures/network_timeline.png; the sweep table net_ columns."""
    out = write_run(simulate(_rendezvous(*RENDEZVOUS_TDMA)), tmp_run, plot=True)
    summary = json.loads((out / "summary.json").read_text())
    network = summary["network"]
    assert network["mac"] == "tdma" and network["totals"]["transmissions"] > 0
    assert network["totals"]["delivery_ratio"] == 1.0 and network["totals"]["collisions"] == 0
    assert summary["totals"]["broadcasts"] == network["totals"]["bits_offered"] // 128
    assert (out / "figures" / "network_timeline.png").stat().st_size > 0
    point = SweepPoint(index=0, values={"channel.mac.slot": 1.0}, seed=0, resolved="", id="p0")
    table = summary_table([point], [summary])
    assert table.column("net_transmissions").to_pylist() == [network["totals"]["transmissions"]]
    assert "net_delay_bound" in table.column_names


def test_a_scenario_warning_prints_one_line(capsys):
    """``on_violation: warn``: the command prints one ``warning:`` line and runs."""
    from etcsim.cli import main

    overrides = [*GUARD, "channel.mac.on_violation=warn"]
    status = main(["validate", "rendezvous", *(f"--set={o}" for o in overrides)])
    err = capsys.readouterr().err
    assert status == 0
    assert err.count("\n") == 1 and err.startswith("warning: ") and "channel.mac.guard" in err
