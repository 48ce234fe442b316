"""Spec 02 §9 items 5-8, 10, 11 and the soft targets on the §2.7 six-agent example."""

import json
from pathlib import Path

import numpy as np
import pyarrow.compute as pc
import pytest
from scipy.integrate import solve_ivp

from etcsim.analysis.figures import saw_tooth
from etcsim.analysis.metrics import signal_matrix, xi_norm
from etcsim.consensus.mechanism import resolve_gains
from etcsim.runner import simulate
from tests.conftest import broadcasts, scenario

GOLDEN = (
    Path(__file__).resolve().parent.parent / "golden" / "consensus_six_agents_first_events.json"
)


@pytest.fixture(scope="module")
def etc_a():
    return simulate(scenario("consensus_six_agents"))


@pytest.fixture(scope="module")
def etc_b():
    return simulate(scenario("consensus_six_agents_etc_b"))


def test_initial_states_are_matlabs_default_stream(etc_a):
    """§8.1.5: x1 = -5 rand(4,1), x2..6 = 5 rand(4,1) after rng('default'); ||xi(0)|| = 14.2966."""
    x0 = etc_a.scenario.params.initial()
    np.testing.assert_allclose(
        x0[0], [-4.07361843, -4.52895969, -0.63493408, -4.56687928], atol=1e-8
    )
    np.testing.assert_allclose(x0[5], [3.27870350, 0.17855839, 4.24564653, 4.66996624], atol=1e-8)
    t, x = signal_matrix(etc_a.signals, "x", 6)
    assert xi_norm(x, etc_a.topology)[0] == pytest.approx(14.2966, abs=1e-4)


@pytest.mark.parametrize("law", ["etc_a", "etc_b"])
def test_error_confinement_and_iet_bound(law, etc_a, etc_b):
    """Items 5-6: ||e_i|| <= h_i + 1e-8 at every logged instant; IET / bound >= 0.99 always."""
    run = etc_a if law == "etc_a" else etc_b
    m = run.summary["metrics"]
    assert m["error_excess_max"] <= 1e-8
    assert m["iet_bound_ratio_min"] >= 0.99


def test_no_zeno_etc_a(etc_a):
    """Item 7: 3..200 events per agent, total <= 600, min IET >= 2 ms."""
    agents = etc_a.summary["agents"].values()
    assert all(3 <= a["broadcasts"] <= 200 for a in agents)
    assert etc_a.summary["totals"]["broadcasts"] <= 600
    assert min(a["iet_min"] for a in agents) >= 2e-3


def test_no_zeno_etc_b(etc_b):
    """Item 7: ETC-B total <= 1500, min IET >= 2 ms."""
    assert etc_b.summary["totals"]["broadcasts"] <= 1500
    assert min(a["iet_min"] for a in etc_b.summary["agents"].values()) >= 2e-3


def _max_xi(run, t_lo, t_hi):
    t, x = signal_matrix(run.signals, "x", run.topology.n)
    xi = xi_norm(x, run.topology)
    return xi[(t >= t_lo) & (t <= t_hi)].max()


def test_ultimate_bounds_hold(etc_a, etc_b):
    """Item 8: max ||xi|| over [8, 10] s is below r1 (ETC-A) and r2 (ETC-B)."""
    assert _max_xi(etc_a, 8.0, 10.0) <= etc_a.summary["metrics"]["r1"]
    assert _max_xi(etc_b, 8.0, 10.0) <= etc_b.summary["metrics"]["r2"]
    # §8.1.8 re-simulation [proto]: 0.0151 and 0.0090.
    assert _max_xi(etc_a, 8.0, 10.0) == pytest.approx(0.0151, rel=0.05)


def test_continuous_communication_converges():
    """Item 8: C-C gives ||xi(10)|| < 1e-2 with no message."""
    run = simulate(scenario("consensus_six_agents_continuous"))
    assert run.summary["totals"]["broadcasts"] == 0
    assert run.summary["metrics"]["xi_norm_final"] < 1e-2


@pytest.mark.slow
def test_ultimate_bound_long_horizon():
    """Item 8: over [20, 30] s (horizon 30 s) the maximum of ||xi|| is <= r1 / 10."""
    run = simulate(scenario("consensus_six_agents", "horizon=30.0", "output.dt=0.05"))
    assert _max_xi(run, 20.0, 30.0) <= run.summary["metrics"]["r1"] / 10


def centralised_etc_a(run, t_end):
    """The network under A6 as one ODE in (x, xhat) with one event per agent (spec 02 §4.6)."""
    p = run.scenario.params
    gains = resolve_gains(p, run.topology)
    model = run.scenario.params
    A, B = np.array(model.A), np.array(model.B)
    G = B @ gains.gain
    adj = run.topology.adjacency
    deg = adj.sum(axis=1)
    N, n = 6, 4
    h = p.threshold

    def f(x):
        out = np.zeros_like(x)
        out[..., 3] = -0.333 * np.sin(x[..., 2])
        return out

    def rhs(t, y):
        x, xh = y[: N * n].reshape(N, n), y[N * n :].reshape(N, n)
        u_part = deg[:, None] * x - adj @ xh
        dx = x @ A.T + f(x) + u_part @ G.T
        dxh = xh @ A.T + f(xh)
        return np.concatenate([dx.ravel(), dxh.ravel()])

    def event(i):
        def g(t, y):
            x, xh = y[i * n : (i + 1) * n], y[N * n + i * n : N * n + (i + 1) * n]
            return np.linalg.norm(x - xh) - h(t)

        g.terminal, g.direction = True, 1.0
        return g

    events = [event(i) for i in range(N)]
    x0 = p.initial()
    y, t = np.concatenate([x0.ravel(), x0.ravel()]), 0.0
    times = [[] for _ in range(N)]
    samples = {}
    grid = np.arange(0.0, t_end + 1e-9, 0.05)
    while t < t_end:
        sol = solve_ivp(
            rhs,
            (t, t_end),
            y,
            method="DOP853",
            rtol=1e-12,
            atol=1e-14,
            events=events,
            dense_output=True,
        )
        hits = [(te[0], i) for i, te in enumerate(sol.t_events) if len(te)]
        t_next, i = min(hits) if hits else (t_end, None)
        for tg in grid[(grid >= t) & (grid < t_next)]:
            samples[round(tg, 6)] = sol.sol(tg)[: N * n].reshape(N, n)
        if i is None:
            break
        y = sol.y_events[i][0].copy()
        y[N * n + i * n : N * n + (i + 1) * n] = y[i * n : (i + 1) * n]
        times[i].append(t_next)
        t = t_next
    return [np.array(ts) for ts in times], samples


def test_matches_centralised_reference(etc_a):
    """Item 10: first events per agent to 1e-6 s and ||xi|| to 1e-6 over the first 1.5 s."""
    ref, samples = centralised_etc_a(etc_a, 1.5)
    got = broadcasts(etc_a)
    for i in range(6):
        k = ref[i].size
        assert k >= 1
        np.testing.assert_allclose(got[i][:k], ref[i], atol=1e-6, rtol=0)
    t, x = signal_matrix(etc_a.signals, "x", 6)
    r = etc_a.topology.left_eigenvector()
    for tg, xr in samples.items():
        k = int(round(tg / 0.01))
        xi_ref = np.linalg.norm(xr - r @ xr)
        assert xi_norm(x[k : k + 1], etc_a.topology)[0] == pytest.approx(xi_ref, abs=1e-6)


def test_golden_first_events(etc_a):
    """Regression on inter-event times: the first events per agent, to 1e-6 s.

    Regenerate with ``python tools/regen_golden.py consensus_six_agents``.
    """
    golden = json.loads(GOLDEN.read_text())
    got = broadcasts(etc_a)
    for agent, times in golden["first_events"].items():
        mine = got[int(agent) - 1][: len(times)]
        diff = np.max(np.abs(mine - np.array(times)))
        assert diff <= 1e-6, f"agent {agent}: max difference {diff:.3g} s"


def test_soft_targets_report(etc_a, capsys):
    """Soft targets of §9, printed; the test fails only on the qualitative pattern."""
    counts = [a["broadcasts"] for a in etc_a.summary["agents"].values()]
    reference = [70, 15, 23, 32, 30, 9]
    with capsys.disabled():
        print(f"\nsix-agent ETC-A events {counts} (spec re-simulation {reference})")
    assert counts[0] == max(counts)
    assert counts[5] in sorted(counts)[:2]
    assert all(0.5 * r <= c <= 1.5 * r for c, r in zip(counts, reference, strict=True))


@pytest.mark.slow
def test_threshold_floor_trend():
    """Soft target: total events non-increasing, ||xi(10)|| non-decreasing in c0."""
    totals, finals = [], []
    for c0 in (1e-4, 1e-3, 1e-2, 1e-1):
        run = simulate(scenario("consensus_six_agents", f"consensus.threshold.c0={c0}"))
        totals.append(run.summary["totals"]["broadcasts"])
        finals.append(run.summary["metrics"]["xi_norm_final"])
    print(f"\nc0 sweep: events {totals}, ||xi(10)|| {np.round(finals, 4).tolist()}")
    assert all(a >= b for a, b in zip(totals, totals[1:], strict=False))
    assert all(a <= b for a, b in zip(finals, finals[1:], strict=False))


def test_iet_bound_holds_with_delay():
    """Item 6: the bound is local, so it holds with a constant 50 ms delay too."""
    run = simulate(scenario("consensus_six_agents", "channel.delay.value=0.05", "horizon=5.0"))
    assert run.summary["metrics"]["iet_bound_ratio_min"] >= 0.99
    assert run.summary["metrics"]["max_receiver_error"] > 1e-3


def _shipped_etc_scenarios():
    from etcsim.cli import shipped_scenarios
    from etcsim.scenario import load_scenario

    names = []
    for path in shipped_scenarios():
        s = load_scenario(path)
        law = getattr(s.params, "law", None) or getattr(s.params, "communication", None)
        covered = path.stem in ("consensus_six_agents", "consensus_six_agents_etc_b")
        if law in ("etc_a", "etc_b", "etc") and not covered:
            names.append(path.stem)
    return names


@pytest.mark.parametrize("name", _shipped_etc_scenarios())
def test_bound_and_confinement_in_every_shipped_example(name):
    """Items 5-6 on every other shipped ETC scenario (the six-agent pair is tested above)."""
    run = simulate(scenario(name))
    m = run.summary["metrics"]
    assert m["error_excess_max"] <= 1e-8
    assert m["iet_bound_ratio_min"] >= 0.99


def test_three_vehicles_reach_agreement():
    """§8.3 re-simulation [proto]: events (29, 82, 67), no events after 3.5 s, agreement."""
    run = simulate(scenario("three_vehicles"))
    times = broadcasts(run)
    assert [t.size for t in times] == [29, 82, 67]
    assert max(t.max() for t in times) < 3.5
    _, x = signal_matrix(run.signals, "x", 3)
    assert abs(x[-1, 0, 0] - x[-1, 1, 0]) + abs(x[-1, 1, 0] - x[-1, 2, 0]) < 1e-6
    u = run.signals.column("u_1").to_numpy()[-3:]
    np.testing.assert_allclose(u, 0.0, atol=1e-6)


@pytest.mark.parametrize("compensate", [False, True])
def test_reset_semantics_with_delay(compensate):
    """Item 11: with a 0.2 s delay the receivers' estimates differ from the senders' replicas;
    with delay compensation they agree again once the message has arrived."""
    run = simulate(
        scenario(
            "three_vehicles",
            "channel.delay.value=0.2",
            f"consensus.delay_compensation={str(compensate).lower()}",
        )
    )
    sig = run.signals.to_pydict()
    replica = dict(
        zip(zip(np.round(sig["t"], 6), sig["agent"], strict=True), sig["xhat_1"], strict=True)
    )
    est = run.estimates.to_pydict()
    t = np.array(est["t"])
    in_flight = np.zeros(t.size, dtype=bool)
    d = run.events.to_pydict()
    for kind, ts in zip(d["kind"], d["t"], strict=True):
        if kind == "broadcast":
            in_flight |= (t >= ts - 1e-9) & (t <= ts + 0.2 + 1e-9)
    gaps = [
        abs(est["estimate_1"][k] - replica[(round(t[k], 6), est["neighbour"][k])])
        for k in np.flatnonzero(~in_flight)
    ]
    settled = max(gaps)
    if compensate:
        assert settled < 1e-9
    else:
        assert settled > 1e-2


def test_python_callable_nonlinearity_through_the_api():
    """A user callable equal to the §2.7 sine term reproduces the library term's events."""
    import dataclasses

    from etcsim.consensus.model import PythonTerm

    def f(x, t):
        out = np.zeros_like(x)
        out[3] = -0.333 * np.sin(x[2])
        return out

    base = scenario("consensus_six_agents", "horizon=1.0")
    custom = dataclasses.replace(
        base, params=dataclasses.replace(base.params, f=PythonTerm(function=f))
    )
    a, b = broadcasts(simulate(base)), broadcasts(simulate(custom))
    for x, y in zip(a, b, strict=True):
        np.testing.assert_allclose(x, y, atol=1e-12)


def test_records_show_each_saw_tooth_touching_its_threshold(etc_a):
    """Per-event records keep ||e_i|| and h_i just before every broadcast: equal to 1e-8 under
    exact monitoring, while the grid signal stays below h (Fig. 2.7b drawn through them)."""
    rec = etc_a.records.to_pydict()
    assert len(rec["t"]) == etc_a.summary["totals"]["broadcasts"]
    assert set(rec["hook"]) == {"trigger"}
    gap = np.abs(np.array(rec["e_norm"]) - np.array(rec["h"]))
    assert gap.max() <= 1e-8
    t, curve = saw_tooth(etc_a.signals, etc_a.records, 1, "e_norm")
    grid = etc_a.signals.filter(pc.equal(etc_a.signals.column("agent"), 1))
    assert curve.size == grid.num_rows + 2 * np.sum(np.array(rec["agent"]) == 1)
    assert np.all(np.diff(t) >= 0)
    first = rec["agent"].index(1)
    k = int(np.searchsorted(t, rec["t"][first]))
    assert curve[k] == pytest.approx(rec["h"][first], abs=1e-8) and curve[k + 1] == 0.0
    assert curve[:k].max() < rec["h"][first]


@pytest.fixture(scope="module")
def reference_10s(etc_a):
    return centralised_etc_a(etc_a, 10.0)[0]


def _first_event_error(reference, *overrides: str) -> float:
    """Largest error of the first ten broadcasts per agent against `reference`, s."""
    got = broadcasts(simulate(scenario("consensus_six_agents", *overrides)))
    return max(
        float(np.max(np.abs(mine[: min(10, ref.size)] - ref[: min(10, ref.size)])))
        for mine, ref in zip(got, reference, strict=True)
    )


def test_every_method_locates_the_first_events(reference_10s):
    """At the shipped tolerances (rtol 1e-9) every method's first ten events per agent lie
    within 1e-6 s of the rtol-1e-12 reference, and DOP853 within 3 times RK45's error: 9.9e-8
    against 4.6e-8 s, measured; 6.4e-6 s while its single-instant states came from its
    interpolant."""
    rk45 = _first_event_error(reference_10s)
    errors = {
        m: _first_event_error(reference_10s, f"solver.method={m}")
        for m in ("DOP853", "LSODA", "RK23", "Radau", "BDF")
    }
    assert rk45 <= 1e-6
    assert max(errors.values()) <= 1e-6, errors
    assert errors["DOP853"] <= 3 * rk45, (errors["DOP853"], rk45)
