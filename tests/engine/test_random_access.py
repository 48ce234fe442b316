"""Random access on the shared medium (spec 07 §5.4, §5.5, §9.1): the hand-computed rows of
NET-HD-1..3, NET-COL-1..2, NET-CAP-1 and NET-CSMA-U1..U4."""

from __future__ import annotations

import numpy as np
import pytest

from etcsim.engine import Topology
from etcsim.engine.channel import DistanceDelay
from etcsim.network.acoustic import AcousticSpec
from etcsim.network.mac import AlohaSpec, BackoffSpec, CsmaSpec, SlottedAlohaSpec
from etcsim.network.phy import PhySpec
from tests.engine.test_network import rows, run_line, same

PHY = PhySpec(bit_rate=100.0)  # 200-bit data messages: T_air = 2.0 s, no preamble
PAIR = [(0.0, 0.0), (750.0, 0.0)]  # tau = 0.5 s
EDGE = Topology.from_edges([[1, 2]], directed=False)


def outcomes(sim, kinds=("deliver", "drop")) -> list[tuple]:
    """(kind, receiver, sender, reason, t) of the receiver rows, in time order."""
    got = [(r["kind"], r["agent"], r["peer"], r["reason"], r["t"]) for r in rows(sim, set(kinds))]
    return sorted(got, key=lambda row: (row[4], row[1]))


def pair(sends_b, mac=None, **kwargs):
    """A at (0, 0) sends at 0, B at (750, 0) at `sends_b`: NET-HD's and NET-CSMA-U's set-up."""
    return run_line(
        [[0.0], sends_b],
        mac=mac or AlohaSpec(),
        phy=kwargs.pop("phy", PHY),
        positions=PAIR,
        topology=EDGE,
        t_end=kwargs.pop("t_end", 10.0),
        **kwargs,
    )


@pytest.mark.parametrize(
    ("b_sends", "expected"),
    [
        (1.0, [("drop", 2, 1, "half_duplex", 2.5), ("drop", 1, 2, "half_duplex", 3.5)]),
        (2.5, [("deliver", 2, 1, None, 2.5), ("deliver", 1, 2, None, 5.0)]),
        (2.4, [("drop", 2, 1, "half_duplex", 2.5), ("deliver", 1, 2, None, 4.9)]),
    ],
    ids=["NET-HD-1", "NET-HD-2", "NET-HD-3"],
)
def test_half_duplex(b_sends, expected):
    """NET-HD-1..3: B sending while A's signal arrives loses it, and A loses B's while A is
    still on the air; touching intervals (B at 2.5) lose nothing."""
    assert same(outcomes(pair([b_sends])), expected), outcomes(pair([b_sends]))


# A (-750, 0), R (0, 0), C (750, 0); A -> R, C -> R, A -> C, C -> A.
COLLISION_LINE = [(-750.0, 0.0), (0.0, 0.0), (750.0, 0.0)]
COLLISION_EDGES = Topology.from_edges([[1, 2], [3, 2], [1, 3], [3, 1]], directed=True)


@pytest.mark.parametrize(
    ("c_sends", "expected"),
    [
        (
            1.5,
            [
                ("drop", 2, 1, "collision", 2.5),
                ("drop", 3, 1, "half_duplex", 3.0),
                ("drop", 2, 3, "collision", 4.0),
                ("deliver", 1, 3, None, 4.5),
            ],
        ),
        (
            2.0,
            [
                ("deliver", 2, 1, None, 2.5),
                ("drop", 3, 1, "half_duplex", 3.0),
                ("deliver", 2, 3, None, 4.5),
                ("deliver", 1, 3, None, 5.0),
            ],
        ),
    ],
    ids=["NET-COL-1", "NET-COL-2"],
)
def test_collisions_are_decided_at_each_receiver(c_sends, expected):
    """NET-COL-1..2: at R, A's [0.5, 2.5) and C's [c + 0.5, c + 2.5) collide when they overlap
    and both pass when they touch; C, on the air, loses A's; A hears C's after its own."""
    sim = run_line(
        [[0.0], [], [c_sends]],
        mac=AlohaSpec(),
        phy=PHY,
        positions=COLLISION_LINE,
        topology=COLLISION_EDGES,
        t_end=10.0,
    )
    assert same(outcomes(sim), expected), outcomes(sim)


@pytest.mark.parametrize("capture", [None, 10.0], ids=["no_capture", "capture_10dB"])
def test_net_cap_1_capture_under_aloha(capture):
    """NET-CAP-1: R (0, 0), A (100, 0), C (-1000, 0), both send at 0: at R [0.0667, 2.0667)
    and [0.6667, 2.6667), RL_A - RL_C = 20.49 dB; both collide, or A is captured."""
    acoustic = AcousticSpec(frequency=25.0, bandwidth=5000.0, source_level=185.0)
    sim = run_line(
        [[], [0.0], [0.0]],
        mac=AlohaSpec(),
        phy=PhySpec(bit_rate=100.0, acoustic=acoustic, capture=capture),
        positions=[(0.0, 0.0), (100.0, 0.0), (-1000.0, 0.0)],
        topology=Topology.from_edges([[2, 1], [3, 1]], directed=True),
        t_end=10.0,
    )
    a_end, c_end = 2.0 + 100 / 1500, 2.0 + 1000 / 1500
    first = "drop" if capture is None else "deliver"
    expected = [(first, 1, 2, "collision" if capture is None else None, a_end)]
    expected.append(("drop", 1, 3, "collision", c_end))
    assert same(outcomes(sim), expected), outcomes(sim)


def test_net_csma_u1_one_persistent_waits_for_the_idle_instant():
    """NET-CSMA-U1: B senses busy at 1.0 until A's signal ends at 2.5; it receives A's message
    at 2.5 (deliveries before a sense, M7), then transmits: A has it at 5.0."""
    sim = pair([1.0], CsmaSpec(persistence="p_persistent", p=1.0))
    assert same([r["t"] for r in rows(sim, {"tx_start"}) if r["agent"] == 2], [2.5])
    expected = [("deliver", 2, 1, None, 2.5), ("deliver", 1, 2, None, 5.0)]
    assert same(outcomes(sim), expected), outcomes(sim)


def test_net_csma_u2_a_signal_not_yet_arrived_is_not_sensed():
    """NET-CSMA-U2: at 0.3 A's signal has not reached B (it does at 0.5): B transmits, and both
    receptions are lost to half duplex (at B 2.5, at A 2.8)."""
    sim = pair([0.3], CsmaSpec(persistence="p_persistent", p=1.0))
    expected = [("drop", 2, 1, "half_duplex", 2.5), ("drop", 1, 2, "half_duplex", 2.8)]
    assert same(outcomes(sim), expected), outcomes(sim)


def test_net_csma_u3_one_attempt_drops_on_a_busy_sense():
    """NET-CSMA-U3: non-persistent, max_attempts 1: B's busy sense at 1.0 is a mac_drop."""
    sim = pair([1.0], CsmaSpec(max_attempts=1))
    got = [(r["agent"], r["t"], r["reason"]) for r in rows(sim, {"mac_drop"})]
    assert same(got, [(2, 1.0, "busy")]), got
    assert not [r for r in rows(sim, {"tx_start"}) if r["agent"] == 2]


def test_net_csma_u4_binary_exponential_backoff():
    """NET-CSMA-U4: A on the air for 1000 s; B's waits after its a-th busy sense are below
    0.1 2^min(a - 1, 3), its transmission starts in [1000.5, 1001.3), and the mean wait at
    e = 3 is 0.4 s within 5 %."""
    sim = pair(
        [1.0],
        CsmaSpec(backoff=BackoffSpec(unit=0.1, min_exp=0, max_exp=3, beb=True)),
        phy=PhySpec(bit_rate=1.0),
        sizes={"data": 1000},
        t_end=1002.0,
    )
    waits = np.array([float(r["reason"]) for r in rows(sim, {"backoff"})])
    a = np.arange(1, len(waits) + 1)
    assert len(waits) > 1000
    assert np.all(waits < 0.1 * 2.0 ** np.minimum(a - 1, 3))
    starts = [r["t"] for r in rows(sim, {"tx_start"}) if r["agent"] == 2]
    assert len(starts) == 1 and 1000.5 <= starts[0] < 1001.3
    assert waits[a >= 4].mean() == pytest.approx(0.4, rel=0.05)


def test_slotted_aloha_sends_at_the_next_boundary():
    """§5.4: ready at 0.3 and 4.1, slots of 2.5 s: on the air at 2.5 and 5.0."""
    sim = pair([0.3, 4.1], SlottedAlohaSpec(slot=2.5), t_end=12.0)
    got = [r["t"] for r in rows(sim, {"tx_start"}) if r["agent"] == 2]
    assert same(got, [2.5, 5.0]), got


def test_aloha_jitter_comes_from_the_mac_stream():
    """§5.1: the jitter is U J from the node's MAC stream: within [t, t + J), the same for a
    seed, another for another seed."""

    def starts(seed):
        sim = pair([1.0], AlohaSpec(jitter=0.5), delay=DistanceDelay(speed=1500.0), seed=seed)
        return [r["t"] for r in rows(sim, {"tx_start"})]

    first = starts(0)
    assert 0.0 <= first[0] < 0.5 and 1.0 <= first[1] < 1.5
    assert starts(0) == first and starts(1) != first


def test_the_summary_of_random_access_has_an_unbounded_delay():
    """§10.1: the network block's ``delay_bound`` is §11's, Infinity for random access."""
    sim = pair([1.0], CsmaSpec())
    block = sim.medium.summary(sim.trace.events_table())
    assert block["delay_bound"] == float("inf")
