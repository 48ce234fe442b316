"""Chapter 1 rendezvous: spec 02 §9 items 9-11 and the centralised single-ODE reference."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from etcsim.analysis.metrics import broadcast_times, signal_matrix, xi_norm
from etcsim.consensus.agent import ConsensusAgent
from etcsim.runner import simulate
from tests.conftest import scenario

EPS = 0.5


def centralised_reference(x0, adjacency, eps, t_end):
    """The whole ETC network as one ODE with N event functions (spec 02 §4.6 cross-check)."""
    n, d = x0.shape
    held = x0.copy()
    x, t = x0.copy(), 0.0
    times = [[] for _ in range(n)]
    lap_in = adjacency.sum(axis=1)

    def rhs(_, y):
        xs = y.reshape(n, d)
        return (-(lap_in[:, None] * xs) + adjacency @ held).ravel()

    def make_event(i):
        def event(_, y):
            return np.linalg.norm(y.reshape(n, d)[i] - held[i]) - eps

        event.terminal, event.direction = True, 1.0
        return event

    events = [make_event(i) for i in range(n)]
    while t < t_end:
        sol = solve_ivp(rhs, (t, t_end), x.ravel(), events=events, rtol=1e-12, atol=1e-14)
        hits = [(te[0], i) for i, te in enumerate(sol.t_events) if len(te)]
        if not hits:
            break
        t, i = min(hits)
        x = sol.y_events[i][0].reshape(n, d)
        held[i] = x[i]
        times[i].append(t)
        # Every agent already at its threshold at this instant fires too (square case).
        for j in range(n):
            if j != i and np.linalg.norm(x[j] - held[j]) - eps >= -1e-9:
                held[j] = x[j]
                times[j].append(t)
    return [np.array(ts) for ts in times]


@pytest.fixture(scope="module")
def etc_run():
    return simulate(scenario("rendezvous"))


@pytest.fixture(scope="module")
def square_run():
    return simulate(scenario("rendezvous_square"))


@pytest.mark.parametrize("name", ["rendezvous", "rendezvous_square"])
def test_matches_centralised_reference(name, etc_run, square_run):
    """Item 10: the distributed run has the reference's event times to 1e-6 s."""
    run = etc_run if name == "rendezvous" else square_run
    x0 = np.array(run.scenario.params.initial_positions)
    ref = centralised_reference(x0, run.topology.adjacency, EPS, run.scenario.horizon)
    got = broadcast_times(run.events, 4)
    for i in range(4):
        assert got[i].size == ref[i].size, f"agent {i + 1}"
        np.testing.assert_allclose(got[i], ref[i], atol=1e-6, rtol=0)


def test_error_confined_to_threshold(etc_run, square_run):
    """Item 9: ||e_j(t)|| <= eps + 1e-8 at every logged instant."""
    for run in (etc_run, square_run):
        e = run.signals.column("e_norm").to_numpy()
        assert e.max() <= EPS + 1e-8
        assert run.summary["metrics"]["error_excess_max"] <= 1e-8


def test_practical_consensus_within_r1(etc_run):
    """Item 9: ||xi(t)|| <= r1 = 2.762 for t >= 5 s (eps = 0.5); V stalls above zero."""
    t, x = signal_matrix(etc_run.signals, "x", 4)
    xi = xi_norm(x, etc_run.topology)
    assert xi[t >= 5.0].max() <= 2.762
    assert xi[0] == pytest.approx(np.linalg.norm(x[0] - x[0].mean(axis=0)))
    metrics = etc_run.summary["metrics"]
    # Spec 02 §8.2 re-simulation [proto]: V(10) = 0.633, max ||xi|| over t >= 5 s = 0.99.
    assert metrics["disagreement_final"] == pytest.approx(0.633, abs=0.01)
    assert metrics["xi_norm_max_second_half"] == pytest.approx(0.99, abs=0.01)


def test_event_counts_and_minimum_iets(etc_run):
    """Spec 02 §8.2 re-simulation [proto]: events (14, 11, 11, 12), min IETs (64, 48, 55, 87) ms."""
    agents = etc_run.summary["agents"]
    assert [agents[str(i)]["broadcasts"] for i in range(1, 5)] == [14, 11, 11, 12]
    iet = [agents[str(i)]["iet_min"] for i in range(1, 5)]
    np.testing.assert_allclose(iet, [0.064, 0.048, 0.055, 0.087], atol=0.0015)
    assert etc_run.summary["totals"]["deliveries"] == sum(
        agents[str(i)]["broadcasts"] * len(etc_run.topology.out_neighbours(i - 1))
        for i in range(1, 5)
    )


def test_square_case_every_agent_triggers_simultaneously(square_run):
    """Item 9: agents 2 and 3 fire at the same instants and neither is lost."""
    got = broadcast_times(square_run.events, 4)
    assert [g.size for g in got] == [16, 14, 14, 16]
    np.testing.assert_array_equal(got[1], got[2])
    d = square_run.events.to_pydict()
    same = [
        a
        for t, k, a in zip(d["t"], d["kind"], d["agent"], strict=True)
        if k == "broadcast" and t == got[1][0]
    ]
    assert same == sorted(same), "same-instant broadcasts are ordered by agent id"


def test_continuous_and_periodic_baselines():
    """Spec 02 §8.2: continuous V(10) = 0.0276; periodic T = 0.1 s sends 100 per agent."""
    cont = simulate(scenario("rendezvous", "rendezvous.communication=continuous"))
    assert cont.summary["totals"]["broadcasts"] == 0
    assert cont.summary["metrics"]["disagreement_final"] == pytest.approx(0.0276, abs=5e-4)
    # Closed form: x(t) = expm(-L t) x0 on the 4-path.
    from scipy.linalg import expm

    lap = cont.topology.laplacian()
    x10 = expm(-10.0 * lap) @ np.array(cont.scenario.params.initial_positions)
    _, x = signal_matrix(cont.signals, "x", 4)
    np.testing.assert_allclose(x[-1], x10, atol=1e-10)
    per = simulate(scenario("rendezvous", "rendezvous.communication=periodic"))
    assert [a["broadcasts"] for a in per.summary["agents"].values()] == [100] * 4


def test_larger_threshold_fewer_events():
    """Soft target: events decrease and the final disagreement grows with eps."""
    runs = [simulate(scenario("rendezvous", f"rendezvous.threshold.value={e}")) for e in (0.1, 0.5)]
    assert runs[0].summary["totals"]["broadcasts"] > runs[1].summary["totals"]["broadcasts"]
    m = [r.summary["metrics"]["disagreement_final"] for r in runs]
    assert m[0] < m[1]


def test_sampled_monitoring_fires_only_on_the_sampling_grid():
    """M2: broadcasts at multiples of Ts only; ||e|| may overshoot h by at most one step."""
    run = simulate(
        scenario(
            "rendezvous",
            "monitoring.mode=sampled",
            "monitoring.Ts=0.01",
            "monitoring.zoh_control=true",
        )
    )
    t = np.concatenate(broadcast_times(run.events, 4))
    np.testing.assert_allclose(t / 0.01, np.round(t / 0.01), atol=1e-6)
    e = run.signals.column("e_norm").to_numpy()
    u = np.abs(run.signals.column("u_1").to_numpy()) + np.abs(run.signals.column("u_2").to_numpy())
    assert e.max() <= EPS + 0.01 * u.max()
    assert 30 <= run.summary["totals"]["broadcasts"] <= 80


class _Probe:
    """Wraps ConsensusAgent.on_message to record each reset a receiver applies."""

    def __init__(self, monkeypatch):
        self.log = []
        original = ConsensusAgent.on_message

        def on_message(agent, t, z, msg):
            reset = original(agent, t, z, msg)
            estimate = agent.estimate(reset.z, msg.src).copy()
            self.log.append((t, agent.agent, msg, estimate))
            return reset

        monkeypatch.setattr(ConsensusAgent, "on_message", on_message)


@pytest.mark.parametrize("delay", [0.0, 0.05])
def test_reset_semantics(monkeypatch, delay):
    """Item 11: a reception sets xhat_ji to the carried x_i(t_i,k), which is the sender's replica
    from its broadcast on. With zero delay the two agree at every instant; with delay they differ
    on (t_sent, t_recv) and agree again from t_recv until the sender's next broadcast."""
    probe = _Probe(monkeypatch)
    run = simulate(scenario("rendezvous", f"channel.delay.value={delay}"))
    assert len(probe.log) == run.summary["totals"]["deliveries"]
    sent = {}  # src -> sorted broadcast times
    for _, _, msg, _ in probe.log:
        sent.setdefault(msg.src, set()).add(msg.t_sent)
    previous = {}  # (dst, src) -> estimate held before this reception
    for t_recv, dst, msg, estimate in probe.log:
        assert t_recv == pytest.approx(msg.t_sent + delay, abs=1e-12)
        np.testing.assert_array_equal(estimate, msg.payload)
        newer = [t for t in sent[msg.src] if msg.t_sent < t <= t_recv]
        if delay == 0.0:
            assert not newer  # replica and estimate reset at the same instant
        elif (dst, msg.src) in previous:
            # On (t_sent, t_recv) the replica is already the payload, the estimate is not.
            assert not np.allclose(previous[(dst, msg.src)], msg.payload, atol=1e-9)
        previous[(dst, msg.src)] = estimate


def test_general_ode_path_matches_exact_lti_path(monkeypatch):
    """The same agents propagated by solve_ivp (lti() -> None) fire at the exact LTI times.

    The late events (8.2 s) cross with a small slope, which amplifies the interpolant's error;
    tighter tolerances than the default keep it below 1e-7 s.
    """
    exact = broadcast_times(simulate(scenario("rendezvous")).events, 4)
    monkeypatch.setattr(ConsensusAgent, "lti", lambda self: None)
    tight = ("solver.rtol=1e-12", "solver.atol=1e-14")
    general = broadcast_times(simulate(scenario("rendezvous", *tight)).events, 4)
    for e, g in zip(exact, general, strict=True):
        assert e.size == g.size
        np.testing.assert_allclose(g, e, atol=1e-7, rtol=0)


def test_scheduled_topology_change():
    """At t = 5 s the path 1-2-3-4 gains the edge 4-1: agent 1 hears agent 4 only from then on."""
    run = simulate(
        scenario(
            "rendezvous",
            "topology_events=[{t: 5.0, graph: {edges: [[1, 2], [2, 3], [3, 4], [4, 1]]}}]",
        )
    )
    d = run.events.to_pydict()
    heard = [
        t
        for t, k, a, p in zip(d["t"], d["kind"], d["agent"], d["peer"], strict=True)
        if k == "deliver" and a == 1 and p == 4
    ]
    assert heard and min(heard) >= 5.0
    static = simulate(scenario("rendezvous"))
    assert run.summary["metrics"]["xi_norm_final"] < static.summary["metrics"]["xi_norm_final"]


def test_switches_for_large_networks():
    """output.estimates=false records no estimates (and no receiver metric); ubar_step=0
    turns the §6.5 diagnostic off; the events and signals are unchanged."""
    full = simulate(scenario("rendezvous"))
    lean = simulate(scenario("rendezvous", "output.estimates=false", "rendezvous.ubar_step=0"))
    assert full.events.equals(lean.events) and full.signals.equals(lean.signals)
    assert full.estimates.num_rows > 0 and lean.estimates.num_rows == 0
    assert lean.summary["metrics"]["max_receiver_error"] is None
    assert lean.summary["metrics"]["iet_bound_ratio_min"] is None
    assert full.summary["metrics"]["iet_bound_ratio_min"] >= 0.99
