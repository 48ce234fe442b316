"""Hard targets of the shipped TDMA scenarios (spec 07 §12.1-§12.3): NET-SC-2, NET-SC-3,
NET-SC-1, the bounds read from ``etcsim info`` of the same scenario."""

import numpy as np
import pyarrow.compute as pc
import pytest

import etcsim
from etcsim.mechanisms import MECHANISMS
from tests.conftest import SCENARIOS, scenario

PROPAGATION_MAX = 150.0 / 1500.0  # range_max over the speed of sound


def info(name: str, *overrides: str) -> dict:
    s = scenario(name, *overrides)
    return MECHANISMS[s.model].info(s)["network"]


def rows(events, kind: str, **where) -> dict:
    mask = pc.equal(events.column("kind"), kind)
    for column, value in where.items():
        mask = pc.and_(mask, pc.equal(events.column(column), value))
    return events.filter(mask).to_pydict()


@pytest.fixture(scope="module")
def mission_a():
    return etcsim.run("cpf_delay_tdma")


def test_mission_a_transmits_in_its_slots_only(mission_a):
    """NET-SC-2: vehicle i's transmissions start at 4 (i - 1) + 20 k, at most 4 of them in 81
    s, and no reception is lost."""
    events = mission_a.events
    for i in range(1, 6):
        starts = np.array(rows(events, "tx_start", agent=i)["t"])
        assert 1 <= len(starts) <= 4
        k = (starts - 4.0 * (i - 1)) / 20.0
        assert np.allclose(k, np.round(k), rtol=0.0, atol=1e-12)
    assert mission_a.summary["totals"]["drops"] == 0
    assert not rows(events, "drop")["t"]


def test_mission_a_first_triggers_wait_for_their_slots(mission_a):
    """NET-SC-2: the first triggers (1.196 s) reach the others from 7.5 s (vehicle 2) to 23.5 s
    (vehicle 1, whose slot at 0 found an empty queue), plus d / 1500."""
    events = mission_a.events
    first = {i: min(rows(events, "broadcast", agent=i)["t"]) for i in range(1, 6)}
    assert min(first.values()) == pytest.approx(1.196, abs=1e-3)
    for i, on_air_end in {1: 23.5, 2: 7.5, 3: 11.5, 4: 15.5, 5: 19.5}.items():
        received = min(rows(events, "deliver", peer=i)["t"])
        assert on_air_end <= received <= on_air_end + PROPAGATION_MAX


def test_mission_a_stays_within_the_age_and_receiver_error_bounds(mission_a):
    """NET-SC-2, NET-TDMA-5, C5': staleness <= the age bound 23.6 s and the receiver error <=
    Lemma 3.2's 1.757; every broadcast but the 20 sent and 5 queued at the end superseded."""
    network = info("cpf_delay_tdma")
    summary = mission_a.summary
    assert summary["network"]["totals"]["staleness_max"] <= network["delay_bound"]
    assert summary["metrics"]["max_receiver_error"] <= network["lemma_3_2"]["bound"]
    totals = summary["network"]["totals"]
    assert totals["superseded"] >= summary["totals"]["broadcasts"] - 25


@pytest.fixture(scope="module")
def periodic():
    return etcsim.run("cpf_delay_tdma_periodic")


def test_periodic_twin_supersedes_all_but_one_sample_per_slot(periodic):
    """NET-SC-3 (newest_per_kind): 81 broadcasts, 4 transmissions, 76 superseded and 1 queued
    at the end per vehicle; every transmission carries its slot start's sample."""
    summary = periodic.summary
    for i in map(str, range(1, 6)):
        assert summary["agents"][i]["broadcasts"] == 81
        row = summary["network"]["agents"][i]
        assert (row["transmissions"], row["superseded"], row["queued_end"]) == (4, 76, 1)
        assert 3.5 <= row["age_max"] <= 3.5 + 150.0 / 1500.0
        assert 22.5 <= row["staleness_max"] <= 22.5 + 150.0 / 1500.0
    assert summary["network"]["totals"]["transmissions"] == 20


def test_periodic_twin_energy(periodic):
    """NET-EN-2: vehicle 1 transmits 11.5 s (its last packet clipped at 81 s), the others 14 s:
    575 + 0.158 x 69.5 J and 700 + 0.158 x 67 J, 3428.3 J in all."""
    network = periodic.summary["network"]
    assert network["agents"]["1"]["energy_j"] == pytest.approx(575 + 0.158 * 69.5, rel=1e-9)
    for i in "2345":
        assert network["agents"][i]["energy_j"] == pytest.approx(700 + 0.158 * 67, rel=1e-9)
    assert network["totals"]["energy_j"] == pytest.approx(3428.3, abs=0.05)


# The slot sweep of cpf_delay_coordination_tdma and the bit-rate sweep at the tightest slot
# (spec 07 §12.3): (slot, bit rate).
SWEEPS = [(4.0, 80.0), (8.0, 80.0), (16.0, 80.0), (2.3, 160.0), (0.9, 1280.0)]


@pytest.mark.parametrize(("slot", "bit_rate"), SWEEPS, ids=[f"{s:g}s-{b:g}" for s, b in SWEEPS])
def test_coordination_over_tdma_stays_within_the_bounds(slot, bit_rate):
    """NET-SC-1 at every point: staleness <= the age bound 5 slot + airtime + 0.1 s and the
    receiver error <= 0.105 + 0.008 x the bound (Lemma 3.2), with no drops."""
    overrides = (f"channel.mac.slot={slot}", f"channel.phy.bit_rate={bit_rate}")
    network = info("cpf_delay_coordination_tdma", *overrides)
    airtime = 0.3 + 256.0 / bit_rate
    assert network["delay_bound"] == pytest.approx(5 * slot + airtime + 0.1, rel=1e-12)
    run = etcsim.run("cpf_delay_coordination_tdma", overrides=dict(o.split("=") for o in overrides))
    summary = run.summary["network"]
    assert summary["totals"]["staleness_max"] <= network["delay_bound"]
    assert run.metrics["max_receiver_error"] <= network["lemma_3_2"]["bound"]
    assert run.summary["totals"]["drops"] == 0


@pytest.fixture(scope="module")
def refreshed():
    return etcsim.run(
        "cpf_delay_coordination_tdma", overrides={"channel.queue.refresh": "transmit"}
    )


def test_refresh_on_transmit_stamps_each_message_with_its_on_air_start(refreshed):
    """Decisions 2: with ``refresh: transmit`` every message carries the sender's gamma of its
    on-air start, so its age on arrival is the airtime and propagation (3.5 + 0.1 s) alone."""
    got = [(r["t_sent"], r["t_tx"]) for r in refreshed.events.to_pylist() if r["kind"] == "deliver"]
    assert got and all(t_sent == t_tx for t_sent, t_tx in got)
    assert refreshed.summary["network"]["totals"]["age_max"] == pytest.approx(3.6, abs=1e-9)


def test_refresh_on_transmit_keeps_the_bounds_and_tightens_the_error(refreshed):
    """Slot-aligned ETC: the receiver error stays within Lemma 3.2's bound and below plain
    ETC's on the same network (0.188 against 0.211, measured); no drops."""
    network = info("cpf_delay_coordination_tdma")
    plain = etcsim.run("cpf_delay_coordination_tdma")
    error = refreshed.metrics["max_receiver_error"]
    assert error <= network["lemma_3_2"]["bound"]
    assert error < plain.metrics["max_receiver_error"]
    assert refreshed.summary["totals"]["drops"] == 0


def test_refresh_on_transmit_needs_a_refreshable_kind(capsys):
    """A model whose messages have no refresh hook refuses ``transmit`` in one line."""
    from etcsim import cli

    path = SCENARIOS / "traffic_aloha.yaml"
    assert cli.main(["validate", str(path), "--set", "channel.queue.refresh=transmit"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (
        f"error: {path}: channel.queue.refresh: expected sample (the traffic model refreshes "
        "none of its messages at transmission), found transmit"
    )
