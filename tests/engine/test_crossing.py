"""The crossing search (`etcsim.engine.crossing`): hidden excursions, the margin rule, the
invariant check, and their books in the run summary and on the command line."""

import json
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from etcsim.cli import main
from etcsim.engine import (
    ChannelSpec,
    LtiDynamics,
    LtiPropagator,
    Topology,
    Trigger,
    propagate_ode,
)
from etcsim.engine.agent import HybridAgent
from etcsim.engine.crossing import CrossingScan, suspect_windows, violations
from etcsim.engine.integrate import SolverStats
from etcsim.runner import simulate
from tests.conftest import Ticker, run_behaviours, scenario

# z' = 1 from 0 (z = t); the trigger is a parabola above zero only on |t - 0.37| < 0.005.
BUMP = Trigger("bump", lambda t, z: 1e-2 - 400.0 * (z[0] - 0.37) ** 2)
BUMP_ROOT = 0.37 - 0.005
RAMP = LtiDynamics(np.zeros((1, 1)), np.ones(1))


def test_solve_ivp_alone_misses_the_bump():
    """The defect: one solver step spans the excursion and both step ends are negative."""
    event = lambda t, z: BUMP.g(t, z)  # noqa: E731
    event.direction = 1.0
    sol = solve_ivp(lambda t, z: np.ones(1), (0.0, 5.0), [0.0], events=[event], rtol=1e-9)
    assert sol.t_events[0].size == 0
    assert any(a < BUMP_ROOT and b > 0.375 for a, b in zip(sol.t, sol.t[1:], strict=False))


@pytest.mark.parametrize("method", ["RK45", "RK23", "DOP853", "LSODA", "BDF", "Radau"])
def test_ode_path_finds_a_bump_inside_one_step(method):
    """Every solver method: the first root of a bump narrower than a step, to 1e-9 s."""
    seg = propagate_ode(
        lambda t, z: np.ones(1), 0.0, np.zeros(1), 5.0, [BUMP], rtol=1e-9, atol=1e-12, method=method
    )
    assert seg.which == 0
    assert seg.t1 == pytest.approx(BUMP_ROOT, abs=1e-9)
    assert seg.stats.maxima >= 1


def test_lti_path_finds_a_bump_between_grid_points():
    """A scan grid of 1.25 s (four windows on [0, 5]) still finds the 10 ms excursion exactly."""
    seg = LtiPropagator(RAMP, scan_step=2.0).propagate(0.0, np.zeros(1), 5.0, [BUMP])
    assert seg.needs_refine
    while seg.needs_refine:
        seg.refine()
    assert seg.which == 0
    assert abs(seg.t1 - BUMP_ROOT) < 1e-12


def test_lti_peak_of_an_oscillation_between_grid_points():
    """x = cos(t - 1.3) against 0.9999: above only for 14 ms around 1.3 s, grid step 0.5 s."""
    rotation = LtiDynamics(np.array([[0.0, -1.0], [1.0, 0.0]]), np.zeros(2))
    peak = Trigger("peak", lambda t, z: z[0] - 0.9999)
    z0 = np.array([math.cos(-1.3), math.sin(-1.3)])
    seg = LtiPropagator(rotation, scan_step=0.5).propagate(0.0, z0, 3.0, [peak])
    while seg.needs_refine:
        seg.refine()
    assert abs(seg.t1 - (1.3 - math.acos(0.9999))) < 1e-12


def test_a_quiet_linear_stretch_is_not_suspect():
    """No curvature and every sample negative: no window to resolve, hence no extra cost."""
    assert suspect_windows(np.array([[-1.0, -0.8, -0.6, -0.4, -0.2]])) == []
    assert suspect_windows(np.linspace(-1.0, -0.1, 40)[None]) == []


def test_only_the_first_sign_change_and_windows_near_zero_are_suspect():
    """A rise on window 3; the bent window 2 before it (its margin reaches zero) is suspect."""
    values = np.array([[-1.0, -0.95, -0.9, -0.05, 0.3, -0.5, 0.4]])
    assert suspect_windows(values) == [(2, 0), (3, 0)]
    values = np.array([[-1.0, -0.9, -0.8, -0.7, 0.3, -0.5, 0.4]])
    assert suspect_windows(values) == [(3, 0)]


def test_a_trigger_at_or_above_zero_at_the_start_is_skipped_until_it_turns_negative():
    """Samples before the first negative one are the restart test's business."""
    assert suspect_windows(np.array([[0.5, 0.1, -0.3, -0.25, -0.2, 0.05]])) == [(4, 0)]
    assert suspect_windows(np.array([[0.5, 0.4, 0.3, 0.2, 0.1]])) == []


def test_windows_of_two_triggers_resolve_to_the_earlier_root():
    """Two triggers suspect in the same window: the earlier root and its trigger win; both
    roots are located, and counted in the stats the scan is given."""
    times = np.linspace(0.0, 4.0, 5)
    late = Trigger("late", lambda t, z: z[0] - 2.5)
    early = Trigger("early", lambda t, z: z[0] - 2.2)
    values = np.array([times - 2.5, times - 2.2])

    def evaluate(t):
        return np.atleast_1d(t)[None] if np.ndim(t) else np.array([t])

    scan = CrossingScan([late, early], times, suspect_windows(values), values, evaluate)
    stats = SolverStats()
    root, which = scan.first_crossing(stats)
    assert stats.roots == 2 and stats.maxima == 0 and stats.nfev > 0
    assert which == 1 and root == pytest.approx(2.2, abs=1e-14)


def test_violations_relative_to_the_threshold_before_the_cut():
    """A sample counts when g > invariant_tol * |scale| and lies before `until`."""
    trig = Trigger("e", lambda t, z: z, scale=lambda t: np.full(np.shape(t), 2.0))
    times = np.array([0.0, 1.0, 2.0, 3.0])
    values = np.array([[1e-7, 3e-6, 0.5, 1.0]])
    found = violations([trig], times, values, 1e-6, until=2.5)
    assert [(v.t, v.excess) for v in found] == [(1.0, 1.5e-6), (2.0, 0.25)]


def _never_fire(self, t, z, forced, due):
    return z, None, []


def test_agent_counts_violations_it_lives_through(monkeypatch):
    """Fault injected: the restart test does not fire a trigger that is >= 0; every check point
    of every lived segment is then a violation, and none after the horizon."""
    monkeypatch.setattr(HybridAgent, "_fire_triggers", _never_fire)
    alone = Topology(np.zeros((1, 1)))
    sim = run_behaviours(
        [Ticker(0, always_fire=True)], alone, ChannelSpec(), t_end=0.5, lti_scan_step=0.1
    )
    found = sim.trace.violations
    assert found and all(a == 0 and name == "always" and x == 1.0 for _, a, name, x in found)
    assert max(t for t, *_ in found) < 0.5
    assert len({t for t, *_ in found}) == len(found)


@pytest.fixture
def injected_violation(monkeypatch):
    """Every LTI segment starting at t = 0 reports one check point with g = 1 at t = 0."""
    propagate = LtiPropagator._propagate_impl

    def faulty(self, seg, z0):
        propagate(self, seg, z0)
        if seg.t0 == 0.0 and seg.triggers:
            seg.checks.append((np.array([0.0]), np.ones((len(seg.triggers), 1))))

    monkeypatch.setattr(LtiPropagator, "_propagate_impl", faulty)


def test_summary_warning_and_strict_exit(injected_violation, tmp_path, capsys):
    """summary.json counts violations in totals and per agent; one warning line on stderr; exit 0,
    or 1 under --strict, with the run folder written either way."""
    out = tmp_path / "run"
    assert main(["run", "rendezvous", "--out", str(out), "--set", "horizon=0.5"]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("warning: 4 trigger invariant violation")
    assert "agent 1, 'state_error' at t=0 s" in err[0]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["totals"]["violations"] == 4
    assert [a["violations"] for a in summary["agents"].values()] == [1, 1, 1, 1]
    strict = tmp_path / "strict"
    args = ["run", "rendezvous", "--out", str(strict), "--set", "horizon=0.5", "--strict"]
    assert main(args) == 1
    assert (strict / "summary.json").is_file()


def test_a_clean_run_counts_zero():
    """Without the fault every count is zero."""
    run = simulate(scenario("rendezvous"))
    assert run.summary["totals"]["violations"] == 0
    assert all(a["violations"] == 0 for a in run.summary["agents"].values())
