"""What ``slap`` refuses before it runs (issue 22): the OCP's work over the run, a speed floor
above v_max, metric windows without samples; and what it accepts at the edge of each."""

import pytest

from etcsim import cli
from etcsim.slap.mpc import SlapMpc, SlapMpcSpec, check_floor
from etcsim.slap.tracker import TrackerLimits
from tests.conftest import SCENARIOS, scenario

SHIPPED = sorted(path.stem for path in SCENARIOS.glob("slap_*.yaml"))


def _validate(capsys, *overrides: str) -> tuple[int, str]:
    argv = ["validate", str(SCENARIOS / "slap_sim1_a.yaml")]
    for item in overrides:
        argv += ["--set", item]
    status = cli.main(argv)
    return status, capsys.readouterr().err


def test_the_work_is_solves_times_starts_times_squared_variables():
    """p (7 N + 5) variables per OCP; three starts with multistart, one without."""
    assert SlapMpcSpec().variables(2) == 94
    assert SlapMpcSpec().work(2, 201) == 201 * 3 * 94**2
    assert SlapMpcSpec(multistart=False, steps=60).work(1, 201) == 201 * 425**2


@pytest.mark.parametrize("name", SHIPPED)
def test_every_shipped_slap_scenario_is_within_max_work(name):
    """The shipped runs leave room: at most a third of ``slap.mpc.max_work``."""
    s = scenario(name)
    p = s.params
    solves = int(s.horizon / p.period + 1e-9) + 1
    assert p.mpc.work(len(p.trackers), solves) <= p.mpc.max_work / 3


def test_raising_max_work_admits_what_the_limit_refused(capsys):
    """N = 60 over 400 s is refused only by the documented limit: raising it validates."""
    status, err = _validate(capsys, "slap.mpc.steps=60")
    assert status == 2 and "raise slap.mpc.max_work" in err
    status, err = _validate(capsys, "slap.mpc.steps=60", "slap.mpc.max_work=2e8")
    assert status == 0, err


def test_a_speed_floor_at_v_max_is_accepted_and_above_it_refused():
    """min_speed = v_max pins v at v_max where reachable; above it the OCP has no speed left,
    and `SlapMpc` refuses it as the scenario does."""
    limits = TrackerLimits()
    assert check_floor(SlapMpcSpec(min_speed=limits.v_max), limits) == []
    with pytest.raises(ValueError, match=r"`min_speed`: expected at most limits\.v_max = 4"):
        SlapMpc(
            SlapMpcSpec(min_speed=4.5), limits, Ts=2.0, sigma=0.5, r_star=100.0, model="A", dz=[[5]]
        )


def test_the_last_step_acted_on_may_open_the_tail_window(capsys):
    """The centre acts on step 199 (t = 398 s) by its deadline 399 s: a tail from 398 s holds
    it (a tail from 399 s is refused, tests/scenario/test_bad_input.py)."""
    status, err = _validate(capsys, "slap.report.tail_start=398")
    assert status == 0, err


def test_two_samples_on_the_output_grid_suffice_for_the_encircling_window(capsys):
    """T_s = 200 s: the samples at 200 and 400 s; T_s = 2.5 s on a 1 s grid: every 5 s."""
    assert _validate(capsys, "slap.period=200", "slap.report.tail_start=0")[0] == 0
    assert _validate(capsys, "slap.period=2.5")[0] == 0
    status, err = _validate(capsys, "slap.period=2.5", "output.dt=2")
    assert status == 0, err
