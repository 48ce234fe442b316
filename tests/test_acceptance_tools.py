"""tools/acceptance: one entry point (`seeded_sweep.acceptance_main`) behind every script.

The scripts run as scripts (their folder on the path); a full run of one seed is
tests/observability/test_ranging.py::test_the_acceptance_tool_runs_on_one_seed.
"""

import importlib.util
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

TOOLS = Path(__file__).resolve().parents[1] / "tools" / "acceptance"
OPTIONS = ("--seeds", "--first-seed", "--workers", "--out", "--scenarios", "--quick", "--fresh")


@pytest.mark.parametrize(
    ("script", "first_seed", "scenario"),
    [("ranging", 0, "ranging_example2"), ("slap", 1, "slap_sim2_b"), ("dec", 10, "dec_3d_3")],
)
def test_every_script_takes_the_shared_options(script, first_seed, scenario):
    """``--help`` of each script lists the same options, its own first seed and scenarios."""
    done = subprocess.run(
        [sys.executable, str(TOOLS / f"{script}.py"), "--help"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    assert all(option in done.stdout for option in OPTIONS)
    assert f"first seed (default {first_seed})" in done.stdout and scenario in done.stdout


@dataclass(frozen=True)
class Line:
    label: str
    quantity: str
    needs: tuple[str, ...]


def test_lines_of_scenarios_not_run_are_counted_and_comparisons_named():
    """A line of a run scenario is checked; one of scenarios none of them run is counted; a
    comparison with a scenario left out is named with what it needs."""
    spec = importlib.util.spec_from_file_location("seeded_sweep", TOOLS / "seeded_sweep.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    lines = [Line("A", "x", ("a",)), Line("A vs B", "ratio", ("a", "b")), Line("C", "y", ("c",))]
    runnable, skipped = module.runnable_lines(lines, {"a": {}}, {"a": "A", "b": "B", "c": "C"})
    assert runnable == lines[:1]
    assert skipped == ["1 lines of the scenarios not run", "A vs B: ratio (needs B)"]
