"""The full CPF loop (spec 03 §8.1): a shortened Mission A in the default suite, the complete
missions under the ``slow`` marker, and the MPC's own guarantees (C10, C12, fallback)."""

import numpy as np
import pytest

from etcsim.analysis.metrics import scalar_matrix
from etcsim.cpf.coordination import DesiredSpeed
from etcsim.cpf.model import lyapunov_law, lyapunov_rate, lyapunov_rate_under_law, path_error
from etcsim.cpf.mpc import PathFollowerMpc, PathFollowerMpcSpec
from etcsim.cpf.paths import LinePaths, build_paths
from etcsim.runner import simulate
from tests.conftest import broadcasts, scenario

EPS = 0.005
CONSTANT = DesiredSpeed(0.02, None, 0.0, (0.0, 1.0))


@pytest.fixture(scope="module")
def short_a():
    return simulate(scenario("cpf_delay", "horizon=20.0"))


def test_inputs_within_bounds(short_a):
    """Item 2 (C1, C12): u in g (v_d +- k_c) within [0.2, 2], |r| <= 0.2, |v_gamma| <= 0.05."""
    m = short_a.summary["metrics"]
    assert 50 * (0.02 - 0.008) - 1e-9 <= m["u_min_seen"] <= m["u_max_seen"]
    assert m["u_max_seen"] <= 50 * (0.02 + 0.008) + 1e-9
    assert m["r_abs_max"] <= 0.2 + 1e-12 and m["v_gamma_abs_max"] <= 0.05 + 1e-12
    assert m["contractive_residual_max"] <= 1e-6
    assert m["mpc_failures"] == 0


def test_first_events_and_inter_event_bound(short_a):
    """Item 7 (C6): first events at tau*(0) = 1.196 s or later, every IET >= tau*(t_k)."""
    times = broadcasts(short_a)
    assert min(t[0] for t in times) >= 1.196 - 1e-6
    assert short_a.summary["metrics"]["iet_bound_ratio_min"] >= 1 - 1e-9
    assert min(np.diff(t).min() for t in times if t.size > 1) >= EPS / 0.07 - 1e-9
    assert short_a.summary["metrics"]["gamma_error_excess_max"] <= 1e-9


def test_receiver_error_bound_full_loop(short_a):
    """C5': |gamma_i - gammahat_ji| <= sup eta + (v_max + v_d) Delta in the full loop."""
    assert short_a.summary["metrics"]["max_receiver_error"] <= 0.105 + 0.07 * 2.0


def test_lyapunov_decreases_between_ticks(short_a):
    """C10 (instantaneous contraction): V_i(t_k+1) - V_i(t_k) <= 5e-3 V_i(0) at the ticks.

    The output grid (0.2 s) is the tick grid, so the logged V_i are the tick values.
    """
    _, V = scalar_matrix(short_a.signals, "V", short_a.topology.n)
    assert np.all(np.diff(V, axis=0) <= 5e-3 * V[0])
    assert np.all(V[-1] < V[0])


def test_mpc_output_respects_bounds_and_contraction(rng):
    """C12 on random states: the first control is in U_pf and satisfies (3.42h) to 1e-6."""
    path = build_paths(LinePaths(a=50.0, c=(0.0,), d=(0.0,)))[0]
    mpc = PathFollowerMpc(
        path, 0.2, PathFollowerMpcSpec(), 0.2, (0.3, 0.06, 0.09), CONSTANT, 0.008, 1.0, [1.0]
    ).build()
    for _ in range(10):
        ex, ey = rng.normal(0, 10, 2)
        epsi = rng.uniform(-3, 3)
        _, _, g, kappa, _ = path.at(0.0)
        u = g * 0.02
        fallback = lyapunov_law(ex, ey, epsi, g, kappa, u, 0.3, 0.06, 0.09)
        sol = mpc.solve(np.array([ex, ey, epsi, 0.0]), 0.0, np.array([0.0]), fallback)
        assert abs(sol.v_gamma) <= 0.05 and abs(sol.r) <= 0.2
        lhs = lyapunov_rate(ex, ey, epsi, sol.v_gamma, sol.r, g, kappa, u, 0.09)
        assert lhs <= lyapunov_rate_under_law(ex, ey, epsi, 0.3, 0.06, 0.09) + 1e-6


def test_ipopt_failure_falls_back_to_the_lyapunov_law():
    """An IPOPT failure (here: one iteration allowed) applies u_n and is counted."""
    path = build_paths(LinePaths(a=50.0, c=(0.0,), d=(0.0,)))[0]
    mpc = PathFollowerMpc(
        path,
        0.2,
        PathFollowerMpcSpec(max_iter=1),
        0.2,
        (0.3, 0.06, 0.09),
        CONSTANT,
        0.008,
        1.0,
        [1.0],
    ).build()
    ex, ey, epsi = path_error(-5.0, -23.0, 1.57, *path.at(0.0)[:2], path.at(0.0)[4])
    fallback = lyapunov_law(ex, ey, epsi, 50.0, 0.0, 1.0, 0.3, 0.06, 0.09)
    sol = mpc.solve(np.array([ex, ey, epsi, 0.0]), 0.0, np.array([0.0]), fallback)
    assert not sol.success
    assert (sol.v_gamma, sol.r) == pytest.approx(fallback)
    run = simulate(scenario("cpf_delay", "horizon=2.0", "cpf.mpc.max_iter=1"))
    assert run.summary["metrics"]["mpc_failures"] > 0


def test_solvers_are_built_once_per_vehicle(monkeypatch):
    import casadi

    calls = []
    original = casadi.nlpsol
    monkeypatch.setattr(casadi, "nlpsol", lambda *a, **k: calls.append(1) or original(*a, **k))
    run = simulate(scenario("cpf_delay", "horizon=4.0"))
    assert len(calls) == 5
    assert run.summary["metrics"]["mpc_solves"] == 5 * 21


def test_continuous_oracle_baseline():
    """Item 9: the oracle loop sends nothing and coordinates at least as well as ETC."""
    run = simulate(scenario("cpf_delay", "horizon=20.0", "cpf.comm.mode=continuous"))
    assert run.summary["totals"]["broadcasts"] == 0
    etc = simulate(scenario("cpf_delay", "horizon=20.0"))
    assert run.summary["metrics"]["iae_xi"] <= etc.summary["metrics"]["iae_xi"]


def _mission_targets(run, proto_counts):
    m = run.summary["metrics"]
    horizon = run.scenario.horizon
    assert m["V_final_ratio_max"] <= 1e-4
    _, ex = scalar_matrix(run.signals, "ex", run.topology.n)
    _, ey = scalar_matrix(run.signals, "ey", run.topology.n)
    assert np.abs(ex[-1]).max() < 0.05 and np.abs(ey[-1]).max() < 0.05
    assert m["final_gamma_spread"] <= 6 * EPS
    assert m["final_gamma_spread"] * 3 <= m["max_gamma_spread"]
    times = broadcasts(run)
    every = np.concatenate(times)
    assert every.max() < 0.75 * horizon, "no broadcasts in the last 25 % of the run"
    assert np.sum(every < horizon / 3) > np.sum(every >= horizon / 3)
    for got, proto in zip((t.size for t in times), proto_counts, strict=True):
        assert proto / 2 <= got <= proto * 2
    assert m["gamma_error_excess_max"] <= 1e-9
    assert m["iet_bound_ratio_min"] >= 1 - 1e-9
    assert m["mpc_failures"] == 0
    assert m["r_abs_max"] <= 0.2 + 1e-12 and m["v_gamma_abs_max"] <= 0.05 + 1e-12
    assert m["max_receiver_error"] <= 0.105 + 0.07 * 2.0


@pytest.mark.slow
def test_mission_a():
    """§8.1 items 2-7 on Mission A (81 s, 2 s delays)."""
    run = simulate(scenario("cpf_delay"))
    _mission_targets(run, [9, 6, 10, 11, 16])
    assert run.summary["metrics"]["u_min_seen"] >= 0.6 - 1e-9


@pytest.mark.slow
def test_mission_b():
    """§8.1 items 2-7 on Mission B (201 s, 2 s delays)."""
    run = simulate(scenario("cpf_circular_delay"))
    _mission_targets(run, [33, 12, 34, 20, 46])
