"""Hard targets of the shipped TDMA scenarios (spec 07 §12.2, §12.3): NET-SC-3, NET-SC-1."""

import pytest

import etcsim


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


def test_coordination_over_tdma_stays_within_the_bounds():
    """NET-SC-1 at the 4 s slot: staleness <= 23.6 s and the receiver error <= 0.105 +
    0.008 * 23.6 (Lemma 3.2), with no drops."""
    run = etcsim.run("cpf_delay_coordination_tdma")
    network = run.summary["network"]
    assert network["delay_bound"] == pytest.approx(23.6, rel=1e-12)
    assert network["totals"]["staleness_max"] <= 23.6
    assert run.metrics["max_receiver_error"] <= 0.105 + 0.008 * 23.6
    assert run.summary["totals"]["drops"] == 0
