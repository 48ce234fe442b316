"""Chapter 6 over real media (spec 07 §11.2, §12.4, §12.5): the DEKF and coord messages on a
TDMA and a CSMA network, ``etcsim info``'s fusion-deadline checks and the hard targets."""

import math

import pyarrow.compute as pc
import pytest

import etcsim
from etcsim.mechanisms import MECHANISMS
from tests.conftest import scenario


def info(name: str, *overrides: str) -> dict:
    s = scenario(name, *overrides)
    return MECHANISMS[s.model].info(s)["network"]


def test_net_info_3_tdma():
    """NET-INFO-3: both kinds one 512-bit PSK520 frame of 1.284615 s, A_i = 2.569231 s, the
    age bound 12 + 2.569231 + 0.1 s, every pair late (min delay 1.28 s > tau_f = 0), and a pair
    every epoch would need 0.642 s/s against 0.3: load 2.141026, no epoch capacity."""
    network = info("dec_2d_3_etc_tdma")
    air = 0.3 + 512 / 520
    for kind in ("dekf", "coord"):
        assert network["kinds"][kind]["airtime"] == pytest.approx(air, rel=1e-9)
        assert network["kinds"][kind]["airtime"] == pytest.approx(1.284615, abs=5e-7)
    for row in network["agents"].values():
        assert row["keys_airtime"] == pytest.approx(2 * air, rel=1e-9)
        assert row["load"] == pytest.approx(air / 2.0 / 0.3, rel=1e-9)
        assert row["load"] == pytest.approx(2.141026, abs=5e-7)
    assert network["delay_bound"] == pytest.approx(12 + 2 * air + 0.1, rel=1e-9)
    assert network["delay_bound"] == pytest.approx(14.669231, abs=5e-7)
    dekf = network["dekf"]
    assert dekf["min_delay"] == pytest.approx(air, rel=1e-9)
    assert (dekf["on_time"], dekf["epoch_capacity"]) == ("none", False)


def test_net_info_4_csma():
    """NET-INFO-4: random access has no age bound (Infinity); the pairs are late still."""
    network = info("dec_2d_3_etc_csma")
    assert network["delay_bound"] == math.inf
    assert network["dekf"]["delay_bound"] == math.inf
    assert network["dekf"]["on_time"] == "none"


def test_a_fusion_deadline_past_the_bound_is_on_time():
    """``dec.fusion_delay`` (below T_s) beyond the age bound: every pair in time; between the
    least delay and the bound: some. 0.3 s slots on a 52 kbit/s modem with a 0.05 s preamble
    (0.0598 s packets) bound the age by 0.9 + 0.12 + 0.1 s."""
    fast = (
        "channel.phy.bit_rate=52000",
        "channel.phy.preamble=0.05",
        "channel.mac={model: tdma, slot: 0.3, guard: 0.1, schedule: [1, 2, 3]}",
    )
    assert info("dec_2d_3_etc_tdma", *fast, "dec.fusion_delay=1.99")["dekf"]["on_time"] == "all"
    assert info("dec_2d_3_etc_tdma", "dec.fusion_delay=1.9")["dekf"]["on_time"] == "some"


def test_dec_without_a_mac_reports_nothing():
    s = scenario("dec_2d_3_etc")
    assert MECHANISMS["dec"].info(s) == {}


@pytest.fixture(scope="module")
def tdma():
    return etcsim.run("dec_2d_3_etc_tdma")


def test_net_sc_4_tdma_hard_targets(tdma):
    """NET-SC-4: staleness within the age bound, no drop rows, and every DEKF pair delivered
    after its epoch's fusion (``dekf_late`` = the dekf deliveries)."""
    events, summary = tdma.events, tdma.summary
    assert summary["network"]["totals"]["staleness_max"] <= info("dec_2d_3_etc_tdma")["delay_bound"]
    assert summary["totals"]["drops"] == 0
    kinds, msg_kinds = events.column("kind"), events.column("msg_kind")
    delivered = pc.sum(pc.and_(pc.equal(kinds, "deliver"), pc.equal(msg_kinds, "dekf"))).as_py()
    assert summary["metrics"]["dekf_late"] == delivered > 0
