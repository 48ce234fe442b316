"""Modem energy (spec 07 §10.1): NET-EN-1 from the intervals of NET-TDMA-1 (§9.1)."""

import pytest

from etcsim.errors import ScenarioError
from etcsim.network.energy import (
    EnergySpec,
    NodeEnergy,
    busy_times,
    node_energy,
    union_measure,
)
from etcsim.scenario.typed import build

# NET-TDMA-1 (§9.1) by hand: transmissions [t_tx, t_tx + 2.5) and, at every other node, the
# reception [t_tx + tau, t_tx + tau + 2.5) with tau_12 = tau_23 = 0.5 and tau_13 = 1.0 s.
TX = {1: [0.0, 12.0], 2: [4.0, 16.0], 3: [8.0]}
TAU = {(1, 2): 0.5, (2, 3): 0.5, (1, 3): 1.0}
T_AIR, T_END = 2.5, 20.0


def intervals(agent: int) -> tuple[list, list]:
    tx = [(t, t + T_AIR) for t in TX[agent]]
    rx = [
        (t + TAU[tuple(sorted((sender, agent)))], t + TAU[tuple(sorted((sender, agent)))] + T_AIR)
        for sender, starts in TX.items()
        if sender != agent
        for t in starts
    ]
    return tx, rx


def test_net_en_1_energy_of_the_hand_trace():
    """NET-EN-1: powers 10 / 1 / 0.1 W: 58.25, 58.25 and 35.75 J, total 152.25 J."""
    spec = EnergySpec(tx_power=10.0, rx_power=1.0, idle_power=0.1)
    times = {a: busy_times(*intervals(a), T_END) for a in (1, 2, 3)}
    assert times == {1: (5.0, 7.5), 2: (5.0, 7.5), 3: (2.5, 10.0)}
    energy = {a: node_energy(*times[a], T_END, spec) for a in (1, 2, 3)}
    assert energy[1] == NodeEnergy(tx=50.0, rx=7.5, idle=pytest.approx(0.75))
    assert [energy[a].total for a in (1, 2, 3)] == pytest.approx([58.25, 58.25, 35.75])
    assert sum(e.total for e in energy.values()) == pytest.approx(152.25)


def test_the_union_merges_overlaps_and_clips_to_the_window():
    assert union_measure([(0, 2), (1, 3), (5, 6)], 0.0, 10.0) == 4.0
    assert union_measure([(0, 2), (2, 3)], 0.0, 10.0) == 3.0  # touching
    assert union_measure([(4, 6), (0, 10), (2, 3)], 0.0, 10.0) == 10.0  # nested
    assert union_measure([(-1, 1), (9, 12)], 0.0, 10.0) == 2.0
    assert union_measure([(3, 3), (8, 7), (11, 12)], 0.0, 10.0) == 0.0
    assert union_measure([], 0.0, 10.0) == 0.0


def test_reception_while_transmitting_counts_as_transmitting():
    """§10.1: T_rx is the union of receptions minus the node's own transmissions."""
    assert busy_times([(0.0, 2.0)], [(1.0, 3.0), (2.5, 4.0)], 10.0) == (2.0, 2.0)


def test_the_defaults_are_the_micro_modem_powers():
    assert build(EnergySpec, {}, "f.yaml") == EnergySpec(
        tx_power=50.0, rx_power=0.158, idle_power=0.158
    )
    with pytest.raises(ScenarioError, match=r"channel\.energy\.rx_power: expected a value >= 0"):
        build(EnergySpec, {"rx_power": -1.0}, "f.yaml", "channel.energy")


def test_busy_times_longer_than_the_run_are_an_error():
    with pytest.raises(ValueError, match="exceed the run"):
        node_energy(15.0, 10.0, 20.0, EnergySpec())
