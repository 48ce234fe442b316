"""Random access against the closed forms by Monte Carlo (spec 07 §9.2), one seed per point:
NET-ALOHA-1 and NET-SALOHA-1 against the exact finite-N throughput, NET-CSMA-1 against the
finite-N reference beside Kleinrock and Tobagi's S."""

import math

import pytest

from etcsim.network import aloha_pure_finite, aloha_slotted_finite, csma_nonpersistent
from etcsim.runner import simulate
from tests.conftest import scenario

N, T, L = 50, 1.0, 20000.0
LOADS = [0.25, 0.5, 1.0, 2.0]


def metrics(name: str, *overrides: str) -> dict:
    return simulate(scenario(name, *overrides)).summary["metrics"]


@pytest.mark.parametrize(
    ("name", "closed_form"),
    [("traffic_aloha", aloha_pure_finite), ("traffic_slotted_aloha", aloha_slotted_finite)],
    ids=["NET-ALOHA-1", "NET-SALOHA-1"],
)
@pytest.mark.parametrize("load", LOADS)
def test_aloha_throughput(name, closed_form, load):
    """|S - S_N| <= 5 sqrt(S_N T / L) and |G - G_N| <= 5 sqrt(G_N / L) at N = 50, L = 2e4 s."""
    g_n, s_n = closed_form(N, load / (N * T), T)
    m = metrics(name, f"traffic.rate={load / (N * T)!r}")
    assert abs(m["throughput"] - s_n) <= 5 * math.sqrt(s_n * T / L), (m, s_n)
    assert abs(m["channel_traffic"] - g_n) <= 5 * math.sqrt(g_n / L), (m, g_n)


# (a, G, S_ref): spec 07's finite-N (N = 50) reference, 6 seeds of 1e5 s.
CSMA = [
    (0.1, 0.5, 0.30831),
    (0.1, 1.0, 0.43544),
    (0.1, 2.0, 0.52036),
    (0.5, 0.5, 0.22192),
    (0.5, 1.0, 0.24009),
    (0.5, 2.0, 0.17985),
]


@pytest.mark.parametrize(("a", "load", "s_ref"), CSMA)
def test_net_csma_1_nonpersistent_throughput(a, load, s_ref):
    """|S - S_ref| <= 4 sqrt(S_ref T / L) + 0.003, with one attempt per arrival (G = the
    offered load); S_ref lies above Kleinrock and Tobagi's S by the own-node effects (<= 6.8 %)."""
    m = metrics("traffic_csma", f"traffic.rate={load / (N * T)!r}", f"channel.delay.value={a * T}")
    assert abs(m["throughput"] - s_ref) <= 4 * math.sqrt(s_ref * T / L) + 0.003, (m, s_ref)
    assert s_ref >= csma_nonpersistent(load, a)
    assert m["arrival_load"] == pytest.approx(load, abs=5 * math.sqrt(load / L))
