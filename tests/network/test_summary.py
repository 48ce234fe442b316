"""The ``network`` block of ``summary.json`` (spec 07 §10.1) from event rows: NET-TDMA-1 and
NET-EN-1 (§9.1) by hand, then one rule per test for what the hand trace does not reach."""

import json
import math

import pyarrow as pa
import pytest

from etcsim.network.energy import EnergySpec
from etcsim.network.mac import TdmaSpec
from etcsim.network.phy import PhySpec
from etcsim.network.summary import network_summary, receptions, sweep_columns, transmissions
from tests.network.hand_traces import (
    MAC,
    N_AGENTS,
    PHY,
    T_END,
    net_tdma_1,
    receiver_row,
    sender_row,
    table,
)

EN_1 = EnergySpec(tx_power=10.0, rx_power=1.0, idle_power=0.1)


@pytest.fixture
def net():
    return network_summary(net_tdma_1(), T_END, N_AGENTS, MAC, PHY, EN_1, delay_bound=15.5)


def test_net_tdma_1_totals(net):
    """NET-TDMA-1: queue waits 0, 11.0, 1.0, 11.8, 3.0; ages and staleness max 14.8; airtime
    12.5 s, utilisation 0.625; every logical receiver gets its message; nothing queued."""
    totals = net["totals"]
    assert net["mac"] == "tdma"
    assert totals["transmissions"] == 5
    assert totals["bits_offered"] == 1200 and totals["bits_sent"] == 1000
    assert totals["bits_on_air"] == 1000  # no framing: W(B) = B
    assert totals["airtime_s"] == pytest.approx(12.5, abs=1e-12)
    assert totals["utilisation"] == pytest.approx(0.625, abs=1e-12)
    assert totals["delivery_ratio"] == 1.0
    assert totals["queue_wait_mean"] == pytest.approx(5.36, abs=1e-12)
    assert totals["queue_wait_max"] == pytest.approx(11.8, abs=1e-12)
    assert totals["queue_wait_p95"] == pytest.approx(11.64, abs=1e-12)  # 11.0 + 0.8 (11.8 - 11.0)
    assert totals["age_max"] == pytest.approx(14.8, abs=1e-12)
    assert totals["staleness_max"] == pytest.approx(14.8, abs=1e-12)
    assert totals["staleness_max"] <= net["delay_bound"] == 15.5  # NET-TDMA-5
    counts = ("collisions", "half_duplex", "link_drops", "overflow", "mac_drops", "expired")
    assert [totals[k] for k in counts] == [0] * 6
    assert totals["superseded"] == 1 and totals["backoffs"] == 0 and totals["queued_end"] == 0


def test_net_tdma_1_queue_waits_per_sender(net):
    waits = [tx.t_tx - tx.t_sent for tx in transmissions(net_tdma_1(), PHY)]
    assert waits == pytest.approx([0.0, 1.0, 3.0, 11.0, 11.8], abs=1e-12)
    agents = net["agents"]
    assert [agents[a]["queue_wait_max"] for a in "123"] == pytest.approx([11.0, 11.8, 3.0])
    assert [agents[a]["queue_max"] for a in "123"] == [1, 1, 1]


def test_net_tdma_1_per_agent(net):
    """Bits sent 400, 400, 200; TDMA slot utilisation 5/6, 5/6, 2.5/3 (windows [4k, 4k + 3])."""
    agents = net["agents"]
    assert list(agents) == ["1", "2", "3"]
    assert [agents[a]["bits_sent"] for a in "123"] == [400, 400, 200]
    assert [agents[a]["transmissions"] for a in "123"] == [2, 2, 1]
    assert [agents[a]["duty_cycle"] for a in "123"] == pytest.approx([0.25, 0.25, 0.125])
    assert [agents[a]["slot_utilisation"] for a in "123"] == pytest.approx([5 / 6, 5 / 6, 2.5 / 3])
    assert [agents[a]["superseded"] for a in "123"] == [0, 0, 1]
    assert [agents[a]["delivery_ratio"] for a in "123"] == [1.0, 1.0, 1.0]
    # Ages of each sender's deliveries: (1, 2) at 15.5, (2, 2) at 19.0, (3, 2) at 11.5.
    assert [agents[a]["age_max"] for a in "123"] == pytest.approx([14.5, 14.8, 6.5])
    # Agent 3's only transmission carries t_first = 2.0 of the message it superseded.
    assert agents["3"]["staleness_max"] == pytest.approx(9.5, abs=1e-12)
    assert [agents[a]["collisions_rx"] for a in "123"] == [0, 0, 0]


def test_net_en_1_energy(net):
    """NET-EN-1: powers 10 / 1 / 0.1 W: 58.25, 58.25, 35.75 J, total 152.25 J."""
    agents, totals = net["agents"], net["totals"]
    assert [agents[a]["energy_j"] for a in "123"] == pytest.approx([58.25, 58.25, 35.75])
    assert [agents[a]["energy_tx_j"] for a in "123"] == pytest.approx([50.0, 50.0, 25.0])
    assert [agents[a]["energy_rx_j"] for a in "123"] == pytest.approx([7.5, 7.5, 10.0])
    assert totals["energy_j"] == pytest.approx(152.25, abs=1e-9)
    parts = totals["energy_tx_j"] + totals["energy_rx_j"] + totals["energy_idle_j"]
    assert parts == pytest.approx(152.25, abs=1e-9)


def test_net_tdma_1_kinds_and_bound(net):
    assert net["kinds"] == {
        "data": {
            "bits": 200,
            "on_air_bits": 200,
            "airtime": 2.5,
            "transmissions": 5,
            "superseded": 1,
            "age_max": pytest.approx(14.8, abs=1e-12),
        }
    }
    assert net["delay_bound"] == 15.5


def test_the_block_is_json_and_its_keys_follow_the_spec_table(net):
    text = json.dumps(net, allow_nan=False)
    assert json.loads(text)["totals"]["transmissions"] == 5
    assert list(net["totals"]) == [
        "bits_offered", "bits_sent", "bits_on_air", "transmissions", "airtime_s",
        "utilisation", "delivery_ratio", "collisions", "half_duplex", "link_drops",
        "superseded", "overflow", "mac_drops", "expired", "backoffs", "queued_end",
        "queue_wait_mean", "queue_wait_max", "queue_wait_p95", "age_mean", "age_max",
        "age_p95", "staleness_max", "energy_j", "energy_tx_j", "energy_rx_j", "energy_idle_j",
    ]  # fmt: skip


def test_sweep_columns_are_the_totals_and_the_bound(net):
    columns = sweep_columns(net)
    assert columns["net_transmissions"] == 5
    assert columns["net_energy_j"] == pytest.approx(152.25)
    assert columns["net_delay_bound"] == 15.5
    assert list(columns) == [f"net_{k}" for k in net["totals"]] + ["net_delay_bound"]
    unbounded = network_summary(net_tdma_1(), T_END, 3, MAC, PHY, EN_1, delay_bound=math.inf)
    assert sweep_columns(unbounded)["net_delay_bound"] == math.inf


def test_logical_receivers_give_the_delivery_denominator():
    """delivery_ratio = deliver rows / (transmissions x logical receivers)."""
    events = net_tdma_1()
    full = network_summary(events, T_END, 3, MAC, PHY, EN_1, logical_receivers={1: 2, 2: 2, 3: 2})
    assert full["totals"]["delivery_ratio"] == 1.0
    more = network_summary(events, T_END, 3, MAC, PHY, EN_1, logical_receivers={1: 4, 2: 2, 3: 2})
    assert more["totals"]["delivery_ratio"] == pytest.approx(10 / 14)
    assert more["agents"]["1"]["delivery_ratio"] == pytest.approx(0.5)


def test_statistics_over_empty_sets_are_none():
    """A node that sends nothing has no queue waits or ages; its energy is all idle."""
    net = network_summary(net_tdma_1(), T_END, 4, TdmaSpec(slot=4.0, schedule=(1, 2, 3, 4)),
                          PHY, EN_1)  # fmt: skip
    silent = net["agents"]["4"]
    assert silent["transmissions"] == 0 and silent["delivery_ratio"] is None
    assert silent["queue_wait_mean"] is silent["age_p95"] is silent["staleness_max"] is None
    assert silent["energy_j"] == pytest.approx(0.1 * T_END)
    assert silent["slot_utilisation"] == 0.0  # of its window [12, 16]
    empty = network_summary(table([]), T_END, 2, MAC, PHY, EN_1)
    assert empty["totals"]["transmissions"] == 0 and empty["totals"]["age_max"] is None
    assert empty["totals"]["delivery_ratio"] is None and empty["kinds"] == {}


def test_a_transmission_past_the_horizon_is_clipped():
    """Durations are clipped to [0, t_end]: a 2.5 s transmission at 19 s counts 1 s."""
    rows = [
        sender_row(19.0, "broadcast", 1, 1, 19.0, 1),
        sender_row(19.0, "tx_start", 1, 1, 19.0, 0, t_tx=19.0),
    ]
    net = network_summary(table(rows), T_END, 2, MAC, PHY, EN_1)
    assert net["totals"]["airtime_s"] == pytest.approx(1.0)
    assert net["agents"]["1"]["energy_tx_j"] == pytest.approx(10.0)


def test_drop_reasons_are_counted_apart_and_receptions_placed():
    """Collisions and half-duplex losses at b_j; a range drop has no reception interval; a
    loss-model drop's interval comes from ``t_rx_end``; decode time shifts deliveries."""
    phy = PhySpec(bit_rate=100.0, preamble=0.5, decode_time=0.25)
    rows = [
        sender_row(0.0, "broadcast", 1, 1, 0.0, 1),
        sender_row(0.0, "tx_start", 1, 1, 0.0, 0, t_tx=0.0),
        receiver_row(3.25, "deliver", 2, 1, 1, 0.0, 0.0),  # b = 3.0
        receiver_row(3.5, "drop", 3, 1, 1, 0.0, 0.0, "collision"),
        receiver_row(0.0, "drop", 4, 1, 1, 0.0, 0.0, "range"),
        receiver_row(0.0, "drop", 5, 1, 1, 0.0, 0.0, "bernoulli") | {"t_rx_end": 4.0},
    ]
    events = table(rows, {"t_rx_end": pa.float64()})
    found = {r.agent: r.interval for r in receptions(events, phy)}
    assert found == {2: (0.5, 3.0), 3: (1.0, 3.5), 4: None, 5: (1.5, 4.0)}
    net = network_summary(events, T_END, 5, MAC, phy, EN_1)
    totals, agents = net["totals"], net["agents"]
    assert (totals["collisions"], totals["half_duplex"], totals["link_drops"]) == (1, 0, 2)
    assert [agents[a]["link_drops_rx"] for a in "12345"] == [0, 0, 0, 1, 1]
    assert totals["delivery_ratio"] == pytest.approx(0.25)
    assert [agents[a]["energy_rx_j"] for a in "2345"] == pytest.approx([2.5, 2.5, 0.0, 2.5])
    assert agents["2"]["age_max"] is None and totals["age_max"] == pytest.approx(3.25)


def test_a_loss_model_drop_without_its_reception_end_is_an_error():
    rows = [
        sender_row(0.0, "broadcast", 1, 1, 0.0, 1),
        sender_row(0.0, "tx_start", 1, 1, 0.0, 0, t_tx=0.0),
        receiver_row(0.0, "drop", 2, 1, 1, 0.0, 0.0, "bernoulli"),
    ]
    with pytest.raises(ValueError, match=r"expected column t_rx_end on the bernoulli drop"):
        network_summary(table(rows), T_END, 2, MAC, PHY, EN_1)


def test_overheard_receptions_count_in_receive_time_only():
    net = network_summary(net_tdma_1(), T_END, 3, MAC, PHY, EN_1,
                          extra_receptions={3: [(18.0, 21.0)]})  # fmt: skip
    assert net["agents"]["3"]["energy_rx_j"] == pytest.approx(10.0 + 1.0)  # [19, 20) is new
    assert net["totals"]["delivery_ratio"] == 1.0


def test_supersession_chains_carry_the_oldest_sample():
    """t_first follows ``by <seq>`` transitively: 1 by 2, 2 by 3, so 3's staleness is from 0."""
    rows = [
        sender_row(0.0, "broadcast", 1, 1, 0.0, 1),
        sender_row(1.0, "broadcast", 1, 2, 1.0, 1),
        sender_row(1.0, "superseded", 1, 1, 0.0, 1, reason="by 2"),
        sender_row(2.0, "broadcast", 1, 3, 2.0, 1),
        sender_row(2.0, "superseded", 1, 2, 1.0, 1, reason="by 3"),
        sender_row(4.0, "tx_start", 1, 3, 2.0, 0, t_tx=4.0),
        receiver_row(7.0, "deliver", 2, 1, 3, 2.0, 4.0),
    ]
    net = network_summary(table(rows), T_END, 2, MAC, PHY, EN_1)
    assert net["totals"]["age_max"] == pytest.approx(5.0)
    assert net["totals"]["staleness_max"] == pytest.approx(7.0)
    assert net["totals"]["superseded"] == 2 and net["kinds"]["data"]["superseded"] == 2


def test_events_without_the_network_columns_are_refused():
    from tests.network.hand_traces import SCHEMA

    bare = pa.table({f.name: pa.array([], f.type) for f in SCHEMA if f.name != "bits"})
    with pytest.raises(ValueError, match=r"expected the network columns .* found no bits"):
        network_summary(bare, T_END, 2, MAC, PHY, EN_1)
    with pytest.raises(ValueError, match=r"`t_end` must be > 0, found 0.0"):
        network_summary(net_tdma_1(), 0.0, 3, MAC, PHY, EN_1)
