"""No crossing missed: random ETC runs against centralised references (issue: crossings missed
inside a step).

Every case is seeded, runs at most 0.4 s of simulated time over an ideal zero-delay channel and
must report zero invariant violations; the first five broadcasts of every agent must lie within
1e-5 s of an independent centralised solution at rtol 1e-12 (etcsim at its default rtol 1e-9).
"""

import numpy as np
import pytest

from etcsim.cli import shipped_scenarios
from etcsim.consensus.agent import ConsensusAgent
from etcsim.consensus.mechanism import resolve_gains
from etcsim.runner import simulate
from etcsim.scenario import load_scenario
from tests.conftest import broadcasts, scenario
from tests.references import consensus_events, coordination_events

CASES = 50
FIRST = 5
TOL = 1e-5
SIX_AGENT_HORIZON = 0.06
IDEAL = "channel.delay={model: constant, value: 0.0}"
X0_REPRO = [
    [3.11, -3.43, 2.52, 3.16],
    [-0.19, 0.43, 1.62, 2.87],
    [3.16, 0.02, 1.33, 1.31],
    [1.36, -3.67, -3.32, -3.09],
    [0.01, -3.25, 3.53, -0.53],
    [-3.08, 1.39, -0.54, -2.13],
]


def _sine(x):
    """f of thesis §2.7: the fourth component is -0.333 sin(x3)."""
    out = np.zeros_like(x)
    out[..., 3] = -0.333 * np.sin(x[..., 2])
    return out


def _zero(x):
    return np.zeros_like(x)


def _assert_matches(run, reference):
    assert run.summary["totals"]["violations"] == 0
    got = broadcasts(run)
    for i, (mine, ref) in enumerate(zip(got, reference, strict=True)):
        k = min(FIRST, ref.size)
        assert mine.size >= k, f"agent {i + 1}: {mine.size} events, reference {ref.size}"
        diff = np.max(np.abs(mine[:k] - ref[:k]), initial=0.0)
        assert diff <= TOL, f"agent {i + 1}: first events differ by {diff:.3g} s"


def _threshold(rng, c1_max):
    c0, c1, c2 = 10 ** rng.uniform(-3, -2), rng.uniform(0.3, c1_max), rng.uniform(0, 2)
    return f"{{kind: exp_decay, c0: {c0:.6g}, c1: {c1:.6g}, c2: {c2:.6g}}}"


def _six_agent_case(law, seed, method, compiled=True):
    rng = np.random.default_rng([8, seed])
    x0 = rng.uniform(-4, 4, size=(6, 4)).round(4).tolist()
    run = simulate(
        scenario(
            f"consensus_six_agents{'_etc_b' if law == 'etc_b' else ''}",
            "consensus.initial_random=null",
            f"consensus.initial_state={x0}",
            f"consensus.threshold={_threshold(rng, 2.0)}",
            f"horizon={SIX_AGENT_HORIZON}",
            "output.dt=0.04",
            "consensus.ubar_step=0",
            f"solver.method={method}",
            f"solver.compiled={str(compiled).lower()}",
        )
    )
    return run, np.array(x0)


def _six_agent_reference(run, x0, law, t_end):
    p = run.scenario.params
    gain = np.array(p.B) @ resolve_gains(p, run.topology).gain
    A, adjacency = np.array(p.A), run.topology.adjacency
    return consensus_events(A, _sine, gain, adjacency, x0, p.threshold, law, t_end)


# Every method at the same tolerances: the first four on every case, the others on the first
# OTHER_CASES (DOP853 parted from the reference in 5 of 7 cases before its single-instant states
# were re-integrated, `etcsim.engine.integrate._ReintegratedStep`).
SOLVERS = [("RK45", True), ("RK45", False), ("LSODA", True), ("DOP853", True)]
OTHER_SOLVERS = [("RK23", True), ("Radau", True), ("BDF", True)]
OTHER_CASES = 10


@pytest.mark.parametrize("law", ["etc_a", "etc_b"])
def test_six_agent_consensus_against_reference(law):
    """ETC-A and ETC-B on the §2.7 network, random states and thresholds: RK45 compiled and
    scipy's, LSODA and DOP853 on every case, RK23, Radau and BDF on the first ten."""
    for seed in range(CASES):
        solvers = SOLVERS + (OTHER_SOLVERS if seed < OTHER_CASES else [])
        runs = [_six_agent_case(law, seed, *solver) for solver in solvers]
        reference = _six_agent_reference(*runs[0], law, SIX_AGENT_HORIZON)
        for run, _ in runs:
            _assert_matches(run, reference)


def test_rendezvous_against_reference(monkeypatch):
    """Rendezvous (1.4) on the exact LTI path and on the ODE path with RK45 and LSODA."""
    for seed in range(CASES):
        rng = np.random.default_rng([9, seed])
        x0 = rng.uniform(-5, 5, size=(4, 2)).round(4)
        eps = rng.uniform(0.05, 0.5)
        overrides = [
            f"rendezvous.initial_positions={x0.tolist()}",
            f"rendezvous.threshold={{kind: constant, value: {eps:.6g}}}",
            "horizon=0.4",
            "output.dt=0.1",
        ]
        lti = simulate(scenario("rendezvous", *overrides))
        reference = consensus_events(
            np.zeros((2, 2)),
            _zero,
            -np.eye(2),
            lti.topology.adjacency,
            x0,
            lti.scenario.params.threshold,
            "etc_a",
            0.4,
        )
        _assert_matches(lti, reference)
        with monkeypatch.context() as patch:
            patch.setattr(ConsensusAgent, "lti", lambda self: None)
            for method in ("RK45", "LSODA"):
                _assert_matches(
                    simulate(scenario("rendezvous", *overrides, f"solver.method={method}")),
                    reference,
                )


def test_coordination_against_reference():
    """The coordination model (3.19) at zero delay, random parameters, RK45 and LSODA."""
    for seed in range(CASES):
        rng = np.random.default_rng([10, seed])
        gamma0 = rng.uniform(-1, 1, size=5).round(4)
        k_c, mu = rng.uniform(0.3, 1.0), rng.uniform(0.5, 5.0)
        threshold = _threshold(rng, 4.0)
        initial = ", ".join(f"{{x: 0, y: 0, gamma: {g}}}" for g in gamma0)
        overrides = [
            IDEAL,
            "cpf.v_d=1.0",
            "cpf.checks.on_violation=warn",
            f"cpf.vehicles.initial=[{initial}]",
            f"cpf.coordination={{k_c: {k_c:.6g}, tanh_gain: {mu:.6g}}}",
            f"cpf.threshold={threshold}",
            "horizon=0.4",
            "output.dt=0.1",
        ]
        runs = [
            simulate(scenario("cpf_delay_coordination", *overrides, f"solver.method={m}"))
            for m in ("RK45", "LSODA")
        ]
        h = runs[0].scenario.params.threshold
        reference = coordination_events(runs[0].topology.adjacency, gamma0, 1.0, k_c, mu, h, 0.4)
        for run in runs:
            _assert_matches(run, reference)


@pytest.mark.parametrize(
    ("tolerances", "tol"),
    [((), TOL), (("solver.rtol=1e-11", "solver.atol=1e-13"), 1e-6)],
    ids=["rtol 1e-9", "rtol 1e-11"],
)
def test_issue_reproduction_fires_agent_5_on_time(tolerances, tol):
    """ETC-B with the reported states and threshold: agent 5 fires at 0.1980853 s (reference),
    where the unguarded engine carried ||e|| > h until 0.2042 s; every event to 1e-5 s (1e-6 s
    at rtol 1e-11) of the reference."""
    overrides = [
        "consensus.initial_random=null",
        f"consensus.initial_state={X0_REPRO}",
        "consensus.threshold={kind: exp_decay, c0: 0.002, c1: 3.0, c2: 0.5}",
        "horizon=0.3",
        *tolerances,
    ]
    run = simulate(scenario("consensus_six_agents_etc_b", *overrides))
    reference = _six_agent_reference(run, np.array(X0_REPRO), "etc_b", 0.3)
    near = reference[4][(reference[4] > 0.19) & (reference[4] < 0.21)]
    assert near == pytest.approx([0.1980853], abs=1e-6)
    assert run.summary["metrics"]["error_excess_max"] <= 1e-8
    got = broadcasts(run)
    for mine, ref in zip(got, reference, strict=True):
        assert mine.size == ref.size
        np.testing.assert_allclose(mine, ref, atol=tol, rtol=0)


@pytest.mark.parametrize("path", shipped_scenarios(), ids=lambda p: p.stem)
def test_shipped_scenarios_report_no_violation(path):
    """The first seconds of every shipped scenario: zero invariant violations (dec: one DEKF
    epoch of 2 s, the shortest horizon its validation accepts)."""
    short = ["horizon=1.0"]
    model = load_scenario(path).model
    # The metrics' windows lie inside the horizon.
    if model == "ranging":
        short.append("ranging.tail=1.0")
    if model.startswith("dec"):
        short += ["horizon=2.0", "dec.report.tail=1.0", "dec.report.after=0"]
        short += ["dec.report.rate_after=0"]
    if model == "traffic":
        short.append("output.dt=1.0")
    if model == "slap":
        short += ["horizon=4.0", "slap.report.tail_start=0", "slap.report.t_check=2"]
        short += ["slap.report.encircle_start=0"]
    run = simulate(load_scenario(path, short))
    assert run.summary["totals"]["violations"] == 0
