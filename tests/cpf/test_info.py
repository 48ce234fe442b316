"""`info` of the CPF mechanisms: the solvability margins of spec 03 §2 and their verdicts."""

import math

import pytest

from etcsim import cli
from etcsim.errors import ScenarioError
from etcsim.mechanisms import MECHANISMS
from tests.conftest import SCENARIOS, scenario

K_C = "(3.24) k_c <= c_u / g_max (vehicle {})"


def test_info_marks_the_violated_conditions():
    """With on_violation=warn a scenario breaking (3.24) loads, and info names what fails."""
    bad = scenario("cpf_delay", "cpf.coordination.k_c=0.02", "cpf.checks.on_violation=warn")
    report = MECHANISMS["cpf"].info(bad)
    assert {name for name, row in report.items() if not row["holds"]} == {
        K_C.format(i) for i in range(1, 6)
    }
    # c_u / g_max = (50 * 0.02 - 0.2) / 50 = 0.016 on Mission A's parallel lines.
    assert report[K_C.format(1)]["margin"] == pytest.approx(0.016 - 0.02, rel=1e-12)


def test_info_holds_is_the_check_verdict():
    """A margin of -1e-11 holds within the default tolerance, and fails the check without it."""
    k_c = "cpf.coordination.k_c=0.01600000001"
    report = MECHANISMS["coordination"].info(scenario("cpf_delay_coordination", k_c))
    assert report[K_C.format(1)]["margin"] == pytest.approx(-1e-11, rel=1e-3)
    assert report[K_C.format(1)]["holds"]
    with pytest.raises(
        ScenarioError, match=r"cpf\.coordination\.k_c: expected condition \(3\.24\)"
    ):
        scenario("cpf_delay_coordination", k_c, "cpf.checks.tolerance=0")
    strict = scenario(
        "cpf_delay_coordination", k_c, "cpf.checks.tolerance=0", "cpf.checks.on_violation=warn"
    )
    assert not MECHANISMS["coordination"].info(strict)[K_C.format(1)]["holds"]


def test_info_reports_the_tdma_network():
    """NET-INFO-1 (cpf_delay_tdma): airtime, slot and cycle minima, the age bound, Theorem 3.3."""
    network = MECHANISMS["cpf"].info(scenario("cpf_delay_tdma"))["network"]
    assert network["kinds"]["gamma"]["airtime"] == pytest.approx(3.5, rel=1e-9)
    assert network["kinds"]["gamma"]["fits"]
    assert network["min_slot"] == pytest.approx(3.9, rel=1e-9)
    assert network["min_cycle"] == pytest.approx(19.5, rel=1e-9)
    assert network["cycle"] == pytest.approx(20.0, rel=1e-9)
    assert network["tau_max"] == pytest.approx(0.1, rel=1e-9)
    assert network["guard_ok"]
    assert network["delay_bound"] == pytest.approx(23.6, rel=1e-9)
    assert network["theorem_3_3"] == {"holds": True, "reasons": []}


def test_info_lemma_3_2_with_the_age_bound():
    """NET-INFO-1: b = v_max + v_d = 0.07 (cpf), bound 0.105 + 0.07 x 23.6, window version
    0.005 + 0.1 exp(-0.2 x 57.4) + 1.652; the coordination model's b = k_c = 0.008, 0.2938."""
    lemma = MECHANISMS["cpf"].info(scenario("cpf_delay_tdma"))["network"]["lemma_3_2"]
    assert lemma["b"] == pytest.approx(0.07, rel=1e-9)
    assert lemma["bound"] == pytest.approx(1.757, rel=1e-9)
    final = 0.005 + 0.1 * math.exp(-0.2 * (81.0 - 23.6)) + 0.07 * 23.6
    assert lemma["bound_final"] == pytest.approx(final, rel=1e-9)
    assert lemma["bound_final"] == pytest.approx(1.6570010, abs=5e-8)
    assert lemma["sigma"] == {str(i): pytest.approx(1.757, rel=1e-9) for i in range(1, 6)}
    lemma = MECHANISMS["coordination"].info(scenario("cpf_delay_coordination_tdma"))["network"][
        "lemma_3_2"
    ]
    assert lemma["b"] == pytest.approx(0.008, rel=1e-9)
    assert lemma["bound"] == pytest.approx(0.2938, rel=1e-9)


def test_info_lemma_3_2_is_undefined_without_an_age_bound():
    lemma = MECHANISMS["cpf"].info(scenario("cpf_delay_tdma", "channel.queue.policy=fifo"))[
        "network"
    ]["lemma_3_2"]
    assert lemma["bound"] is lemma["bound_final"] is None
    assert set(lemma["sigma"].values()) == {None}


def test_info_load_of_the_periodic_twin():
    """NET-INFO-2: 3.5 s of airtime per second against 3.6 s per 20 s cycle, load 19.444."""
    network = MECHANISMS["cpf"].info(scenario("cpf_delay_tdma_periodic"))["network"]
    for row in network["agents"].values():
        assert row["load"] == pytest.approx(3.5 / 0.18, rel=1e-9)


def test_info_theorem_3_3_fails_without_a_bound():
    """fifo has no age bound, so Theorem 3.3's bounded-delay condition is not shown."""
    network = MECHANISMS["cpf"].info(scenario("cpf_delay_tdma", "channel.queue.policy=fifo"))[
        "network"
    ]
    assert network["delay_bound"] is None
    assert not network["theorem_3_3"]["holds"]


@pytest.mark.parametrize(
    ("policy", "fate"),
    [("newest_per_kind", "0.949 of the messages are superseded"), ("fifo", "queues grow")],
)
def test_validate_warns_when_the_demand_exceeds_the_capacity(capsys, policy, fate):
    """Spec 07 §11.2's load check at validation: one warning line, exit status 0."""
    path = SCENARIOS / "cpf_delay_tdma_periodic.yaml"
    assert cli.main(["validate", str(path), "--set", f"channel.queue.policy={policy}"]) == 0
    err = capsys.readouterr().err.strip()
    assert err == (
        f"warning: {path}: channel.mac: expected the messages to fit the MAC, found agent 1 "
        f"offering 3.5 s of airtime per s against a capacity of 0.18 (load 19.4): {fate}"
    )


def test_validate_is_silent_when_the_demand_fits(capsys):
    """ETC declares no rate, and a 20 s period fits 3.6 s of window per 20 s cycle."""
    for overrides in ([], ["--set", "cpf.comm={mode: periodic, period: 20.0}"]):
        path = SCENARIOS / "cpf_delay_tdma.yaml"
        assert cli.main(["validate", str(path), *overrides]) == 0
        assert capsys.readouterr().err == ""


def test_info_random_access_has_no_delay_bound():
    """NET-INFO-4 (its cpf half): ``cpf_delay_tdma`` over CSMA: delays unbounded (Infinity),
    so Theorem 3.3's bounded-delay condition fails while the run itself is legal."""
    network = MECHANISMS["cpf"].info(scenario("cpf_delay_tdma", "channel.mac={model: csma}"))[
        "network"
    ]
    assert network["delay_bound"] == math.inf
    assert network["lemma_3_2"]["bound"] == math.inf
    assert not network["theorem_3_3"]["holds"]
    assert network["theorem_3_3"]["reasons"] == [
        "delays unbounded: the ISS bound has no finite input"
    ]
