"""`info` of the CPF mechanisms: the solvability margins of spec 03 §2 and their verdicts."""

import pytest

from etcsim.errors import ScenarioError
from etcsim.models import MODELS
from tests.conftest import scenario

K_C = "(3.24) k_c <= c_u / g_max (vehicle {})"


def test_info_marks_the_violated_conditions():
    """With on_violation=warn a scenario breaking (3.24) loads, and info names what fails."""
    bad = scenario("cpf_delay", "cpf.coordination.k_c=0.02", "cpf.checks.on_violation=warn")
    report = MODELS["cpf"].info(bad)
    assert {name for name, row in report.items() if not row["holds"]} == {
        K_C.format(i) for i in range(1, 6)
    }
    # c_u / g_max = (50 * 0.02 - 0.2) / 50 = 0.016 on Mission A's parallel lines.
    assert report[K_C.format(1)]["margin"] == pytest.approx(0.016 - 0.02, rel=1e-12)


def test_info_holds_is_the_check_verdict():
    """A margin of -1e-11 holds within the default tolerance, and fails the check without it."""
    k_c = "cpf.coordination.k_c=0.01600000001"
    report = MODELS["coordination"].info(scenario("cpf_delay_coordination", k_c))
    assert report[K_C.format(1)]["margin"] == pytest.approx(-1e-11, rel=1e-3)
    assert report[K_C.format(1)]["holds"]
    with pytest.raises(
        ScenarioError, match=r"cpf\.coordination\.k_c: expected condition \(3\.24\)"
    ):
        scenario("cpf_delay_coordination", k_c, "cpf.checks.tolerance=0")
    strict = scenario(
        "cpf_delay_coordination", k_c, "cpf.checks.tolerance=0", "cpf.checks.on_violation=warn"
    )
    assert not MODELS["coordination"].info(strict)[K_C.format(1)]["holds"]
