"""Spec 03 claims on the ideal coordination model (3.19): C2-C9, C14, golden inter-event times."""

import json
from pathlib import Path

import numpy as np
import pytest

from etcsim.analysis.metrics import max_estimate_gap, scalar_matrix
from etcsim.cpf.coordination import min_inter_event_time, quiescent_spread_factor
from etcsim.runner import simulate
from tests.conftest import broadcasts, scenario

GOLDEN = (
    Path(__file__).resolve().parent.parent / "golden" / "cpf_delay_coordination_first_events.json"
)
EPS, K_C, DELAY = 0.005, 0.008, 2.0


@pytest.fixture(scope="module")
def delayed():
    return simulate(scenario("cpf_delay_coordination"))


@pytest.fixture(scope="module")
def undelayed():
    return simulate(scenario("cpf_delay_coordination", "channel.delay.value=0.0"))


def test_estimation_error_below_threshold(delayed):
    """C4: |gamma_i - gammahat_i| <= eta_i(t) at every logged instant."""
    assert delayed.summary["metrics"]["gamma_error_excess_max"] <= 1e-9


def test_inter_event_times_and_first_events(delayed):
    """C6: every IET >= tau*(t_k) (root of k_c tau = eta(t_k + tau)); IET >= eps / k_c = 0.625 s;
    first events >= tau*(0) = 5.117 s."""
    assert min_inter_event_time(K_C, delayed.scenario.params.threshold, 0.0) == pytest.approx(
        5.117, abs=1e-3
    )
    assert delayed.summary["metrics"]["iet_bound_ratio_min"] >= 1 - 1e-9
    times = broadcasts(delayed)
    assert min(t[0] for t in times) >= 5.117
    assert min(np.diff(t).min() for t in times) >= EPS / K_C - 1e-9


def test_receiver_error_with_delay(delayed):
    """C5 (3.37): |gamma_i - gammahat_ji| <= sup eta + (v_d,max - v_d,min + k_max) Delta = 0.121."""
    bound = 0.105 + (0.0 + K_C) * DELAY
    assert delayed.summary["metrics"]["max_receiver_error"] <= bound
    assert delayed.summary["metrics"]["max_receiver_error"] > 0.02  # the delay is felt


def test_no_delay_receivers_hold_the_replica(undelayed):
    """C3: without delay gammahat_ji(t) = gammahat_i(t) for every receiver j, at all t."""
    t, replica = scalar_matrix(undelayed.signals, "gamma_hat", undelayed.topology.n)
    assert max_estimate_gap(undelayed.estimates, t, replica[..., None]) <= 1e-9


def test_quiescent_spread_bound(delayed, undelayed):
    """C9: final spread <= c_G max eta = 6 eps; about 3-5 eps [proto], nearly delay-independent."""
    c_g = quiescent_spread_factor(delayed.topology.adjacency)
    for run in (delayed, undelayed):
        spread = run.summary["metrics"]["final_gamma_spread"]
        assert spread <= c_g * EPS
        assert spread >= EPS
    # §7.6 [proto]: 295 broadcasts for eps = 0.005.
    assert delayed.summary["totals"]["broadcasts"] == pytest.approx(295, rel=0.1)


def test_continuous_communication_converges():
    """C2: V_c = xi' L xi / 2 is non-increasing and xi -> 0 with true neighbour parameters."""
    run = simulate(scenario("cpf_delay_coordination", "cpf.comm.mode=continuous"))
    t, gamma = scalar_matrix(run.signals, "gamma", 5)
    z = gamma / 0.02
    xi = z - z.mean(axis=1, keepdims=True)
    lap = run.topology.laplacian()
    v_c = 0.5 * np.einsum("ki,ij,kj->k", xi, lap, xi)
    assert np.all(np.diff(v_c) <= 1e-9)
    assert run.summary["metrics"]["final_gamma_spread"] < 1e-4
    assert run.summary["totals"]["broadcasts"] == 0


def test_sampled_monitoring_events_on_the_grid():
    """C7: with sampled monitoring every event is a multiple of Ts and IETs are >= Ts."""
    run = simulate(
        scenario("cpf_delay_coordination", "monitoring.mode=sampled", "monitoring.Ts=0.2")
    )
    for t in broadcasts(run):
        np.testing.assert_allclose(t / 0.2, np.round(t / 0.2), atol=1e-6)
        assert np.all(np.diff(t) >= 0.2 - 1e-9)


def test_periodic_baseline_counts():
    run = simulate(
        scenario("cpf_delay_coordination", "cpf.comm.mode=periodic", "cpf.comm.period=5.0")
    )
    assert [a["broadcasts"] for a in run.summary["agents"].values()] == [60] * 5


def test_messages_against_threshold():
    """C14: message counts non-increasing, final spread non-decreasing as eps grows."""
    counts, spreads = [], []
    for eps in (0.001, 0.005, 0.02):
        run = simulate(scenario("cpf_delay_coordination", f"cpf.threshold.c0={eps}"))
        counts.append(run.summary["totals"]["broadcasts"])
        spreads.append(run.summary["metrics"]["final_gamma_spread"])
    assert counts[0] > counts[1] > counts[2]
    assert spreads[0] < spreads[1] < spreads[2]


def test_golden_inter_event_times(delayed):
    """Regression: first events per agent to 1e-6 s (python tools/regen_golden.py NAME)."""
    golden = json.loads(GOLDEN.read_text())
    got = broadcasts(delayed)
    for agent, times in golden["first_events"].items():
        diff = np.max(np.abs(got[int(agent) - 1][: len(times)] - np.array(times)))
        assert diff <= 1e-6, f"agent {agent}: max difference {diff:.3g} s"


def test_losses_run_and_are_flagged():
    """Losses are outside the chapter's theory: they must run and be reported."""
    run = simulate(
        scenario("cpf_delay_coordination", "channel.loss={model: bernoulli, p: 0.2}", "horizon=100")
    )
    assert run.summary["totals"]["drops"] > 0
    assert run.summary["metrics"]["outside_theory"] is True


def test_uniform_delays_with_stale_messages():
    """Random delays reorder messages; stale ones are discarded and the run still coordinates."""
    run = simulate(
        scenario("cpf_delay_coordination", "channel.delay={model: uniform, low: 0.0, high: 8.0}")
    )
    assert run.summary["totals"]["stale"] > 0
    assert run.summary["metrics"]["final_gamma_spread"] <= 6 * EPS


def test_records_keep_the_error_at_each_broadcast():
    """Per-event records: |gamma_i - gammahat_i| equals eta_i(t) at every exact broadcast (the
    tops of the Fig. 3.9c saw-tooth, which the 0.5 s output grid misses)."""
    run = simulate(scenario("cpf_delay_coordination", "horizon=60.0"))
    rec = run.records.to_pydict()
    assert len(rec["t"]) == run.summary["totals"]["broadcasts"] > 0
    np.testing.assert_allclose(rec["gamma_err"], rec["eta"], rtol=1e-7)
    grid_peak = np.nanmax(run.signals.column("gamma_err").to_numpy())
    assert grid_peak < max(rec["gamma_err"])
