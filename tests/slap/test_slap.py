"""The ``slap`` model end to end (spec 05 §5.8, §6, §7.2): smoke runs of the four simulations
(S1, S2, PosErr(60 s) < 10 m), S8 against a synchronous reference, S3-S7 on 400 s runs of
Sim 1-A and Sim 2-B, the acoustic channel, a failing OCP, `etcsim info` and one-line errors."""

import json
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from etcsim import cli
from etcsim.analysis.metrics import scalar_matrix
from etcsim.engine.integrate import propagate_ode
from etcsim.engine.simulation import SeedTree
from etcsim.estimation.gaussian import Estimate
from etcsim.estimation.range_array import RangeArrayEKF
from etcsim.estimation.ranges import slant_range
from etcsim.runner import simulate as run
from etcsim.slap.mechanism import gaussian_sum
from etcsim.slap.mpc import SlapMpc, SlapMpcSolution
from etcsim.slap.targets import DriftingTarget
from etcsim.slap.tracker import rhs
from tests.conftest import SCENARIOS, scenario

SIMS = ("slap_sim1_a", "slap_sim1_b", "slap_sim2_a", "slap_sim2_b")
# 62 s: the step at t = 60 s is acted on before the horizon (at the horizon instant itself an
# agent may finish before the last reports reach the centre).
SHORT = ["horizon=62", "slap.report.tail_start=40", "slap.report.t_check=60"]
SHORT += ["slap.report.encircle_start=20"]


def test_the_target_field_in_closed_form_matches_its_integration():
    """q' = [a + b cos(k x), a + b sin(k x)] integrated by DOP853 at 1e-12: within 1e-9 m over
    400 s, from several starts; u(q0) at Table 5.1's q0 = (5, -5) is (0.2878, 0.2479) m/s."""
    t = np.linspace(0.0, 400.0, 801)
    for start in ((5.0, -5.0), (0.0, 0.0), (-40.0, 3.0), (120.0, 7.0)):
        target = DriftingTarget(start)

        def field(_, q):
            return [0.2 + 0.1 * math.cos(0.1 * q[0]), 0.2 + 0.1 * math.sin(0.1 * q[0])]

        sol = solve_ivp(field, (0, 400), start, t_eval=t, rtol=1e-12, atol=1e-12, method="DOP853")
        np.testing.assert_allclose(target.position(t), sol.y.T, rtol=0, atol=1e-9)
        np.testing.assert_allclose(target.velocity(t), [field(0, q) for q in sol.y.T], atol=1e-12)
    np.testing.assert_allclose(
        DriftingTarget((5.0, -5.0)).velocity(0.0), [0.2878, 0.2479], atol=1e-4
    )


def test_the_target_ekf_update_is_the_covariance_form_with_stacked_ranges():
    """Spec 05 §5.2 update with two ranges and depth offsets, against the formulas written out."""
    ekf = RangeArrayEKF("B", 0.5, 1e-4, 1e-5, 2.0)
    prior = Estimate(2.0, [1.0, 2.0, 0.1, -0.2], np.diag([9.0, 4.0, 0.5, 0.5]))
    positions, dz = np.array([[30.0, 40.0], [-20.0, 5.0]]), np.array([-5.0, -8.0])
    y = np.array([52.0, 23.0])
    post = ekf.update(prior, ekf.measurement(2.0, y, positions, dz)).estimate
    q = prior.mean[:2]
    d = np.sqrt(np.sum((positions - q) ** 2, axis=1) + dz**2)
    h = np.hstack([(q - positions) / d[:, None], np.zeros((2, 2))])
    s = h @ prior.cov @ h.T + 0.25 * np.eye(2)
    gain = prior.cov @ h.T @ np.linalg.inv(s)
    np.testing.assert_allclose(post.mean, prior.mean + gain @ (y - d), rtol=1e-12)
    np.testing.assert_allclose(post.cov, (np.eye(4) - gain @ h) @ prior.cov, rtol=1e-9, atol=1e-12)
    a = RangeArrayEKF("A", 0.5, 1e-4, 1e-5, 2.0)
    moved = a.predict(Estimate(0.0, [0.0, 0.0], np.eye(2)), 2.0, [0.3, 0.2])
    np.testing.assert_allclose(moved.mean, [0.6, 0.4])
    np.testing.assert_allclose(moved.cov, (1 + 1e-4) * np.eye(2))


@pytest.mark.parametrize("name", SIMS)
def test_each_simulation_keeps_its_constraints_and_pursues(name):
    """60 s of each simulation: S1 to 1e-6, S2 (every distance below r*), PosErr(60 s) < 10 m,
    no OCP failure, one solve per step."""
    result = run(scenario(name, *SHORT))
    m = result.summary["metrics"]
    assert m["constraint_violation_max"] <= 1e-6
    assert m["distance_violations"] == 0 and m["max_distance"] < 100.0
    assert m["pos_err_t100"] < 10.0  # PosErr at t_check = 60 s
    assert m["mpc_solves"] >= 31 and m["mpc_failures"] == 0
    assert m["late_reports"] == m["lost_reports"] == m["late_commands"] == m["lost_commands"] == 0


def _lambdas(ekf, estimates, steps, period):
    out = []
    for est in estimates:
        cov, row = est.cov, []
        a, q = ekf.step_matrices(period)
        for _ in range(steps):
            cov = a @ cov @ a.T + q
            row.append(2.0 * math.sqrt(np.linalg.eigvalsh(cov[:2, :2])[-1]))
        out.append(row)
    return np.array(out)


def _reference(sc):
    """Algorithm 5.1 as one synchronous loop on the same propagator, OCP, EKF (or Gaussian sum
    of EKFs) and noise streams: plan at t_k, apply plan[0] over [t_k, t_k+1) (within the
    trackers' boxes on v and r), range and estimate at t_k+1."""
    p, seeds = sc.params, SeedTree(sc.seed)
    targets, dz = p.target_paths(), p.depth_offsets
    n, q, ts = len(p.trackers), len(p.targets), p.period
    mpc = SlapMpc(
        p.mpc, p.limits, Ts=ts, sigma=p.sigma, r_star=p.r_star, model=p.target_model, dz=dz
    ).build()
    ekf = RangeArrayEKF(p.target_model, p.sigma, p.ekf.q_a, p.ekf.q_tilde, ts)
    gsf = gaussian_sum(p.ekf.gaussian_sum, ekf)
    rngs = [[seeds.sensor_rng(i, a) for a in range(q)] for i in range(n)]
    estimates = [Estimate(0.0, t.prior, np.diag(t.prior_cov)) for t in p.targets]
    mixtures = [None] * q  # with a Gaussian sum: split at the first ranges, until it settles
    split = [gsf is None] * q
    z = np.array([tr.state for tr in p.trackers])
    states, means, inputs = [], [], []
    for k in range(int(round(sc.horizon / ts)) + 1):
        t_k = k * ts
        if k:
            for a, target in enumerate(targets):
                rows = []
                for i in range(n):
                    d = float(slant_range(z[i, :2], target.position(t_k), dz[i, a]))
                    y = d + p.sigma * float(rngs[i][a].standard_normal())
                    if d <= p.d_max:
                        rows.append((y, z[i, :2], dz[i, a]))
                u = targets[a].velocity(estimates[a].t) if p.target_model == "A" else None
                y = ekf.measurement(
                    t_k, [r[0] for r in rows], [r[1] for r in rows], [r[2] for r in rows]
                )
                if split[a] and mixtures[a] is None:
                    estimates[a] = ekf.update(ekf.predict(estimates[a], t_k, u), y).estimate
                    continue
                if mixtures[a] is None:
                    split[a], mix = True, gsf.split(ekf.predict(estimates[a], t_k, u))
                else:
                    mix = gsf.predict(mixtures[a], t_k, u)
                mix = gsf.reduce(gsf.update(mix, y))
                mixtures[a] = None if gsf.settled(mix) else mix
                estimates[a] = mix.leading
        states.append(z.copy())
        means.append([est.mean for est in estimates])
        velocities = np.array([t.velocity(t_k) for t in targets]) if p.target_model == "A" else None
        solution = mpc.solve(
            z,
            np.array([est.mean for est in estimates]),
            np.array([np.linalg.inv(est.cov) for est in estimates]),
            _lambdas(ekf, estimates, p.mpc.steps, ts),
            velocities,
        )
        m = np.array([plan[0] for plan in solution.plans])
        lim = p.limits  # the trackers' autopilot keeps v and r in their boxes over the step
        for axis, (lo, hi) in enumerate(((lim.v_min, lim.v_max), (lim.r_min, lim.r_max))):
            m[:, axis] = np.minimum(
                np.maximum(m[:, axis], (lo - z[:, 3 + axis]) / ts), (hi - z[:, 3 + axis]) / ts
            )
        inputs.append(m)
        s = sc.solver
        for i in range(n):
            seg = propagate_ode(
                lambda t, x, mi=m[i]: rhs(x, mi),
                t_k,
                z[i],
                t_k + ts,
                [],
                rtol=s.rtol,
                atol=s.atol,
                method=s.method,
                max_step=s.max_step or math.inf,
            )
            z[i] = seg(t_k + ts)
    return np.array(states), np.array(means), np.array(inputs)


@pytest.mark.parametrize("name", ["slap_sim1_a", "slap_sim2_b"])
def test_s8_message_passing_equals_the_synchronous_reference(name):
    """S8: with an ideal channel the run equals the synchronous Algorithm 5.1 to 1e-6: tracker
    states at every t_k, the estimates and the applied accelerations (lookahead = T_s, so both
    integrate the same step boundaries)."""
    sc = scenario(name, *SHORT, "solver.lookahead=2.0")
    result = run(sc)
    states, means, inputs = _reference(sc)
    n = len(sc.params.trackers)
    t, _ = scalar_matrix(result.signals, "x", n)
    at = np.isin(np.round(t, 9), np.round(np.arange(states.shape[0]) * 2.0, 9))
    for j, name_ in enumerate(("x", "y", "chi", "v", "r")):
        _, values = scalar_matrix(result.signals, name_, n)
        np.testing.assert_allclose(values[at], states[:, :, j], rtol=0, atol=1e-6)
    records = result.records
    centre = records.filter(records.column("agent").to_numpy() == n + 1)
    steps = centre.column("step").to_numpy().astype(int)
    acted = steps > 0  # step 0 plans from the priors; the others estimate first
    for a in range(means.shape[1]):
        columns = [f"x_hat_{a + 1}_{j + 1}" for j in range(means.shape[2])]
        got = np.column_stack([centre.column(c).to_numpy() for c in columns])[acted]
        np.testing.assert_allclose(got, means[steps[acted], a], rtol=0, atol=1e-6)
    assert acted.sum() >= 30
    trackers = records.filter(records.column("agent").to_numpy() <= n)
    hooks = trackers.column("hook").to_numpy(zero_copy_only=False)
    applied = trackers.filter(hooks == "message")  # the plan of each step, applied on arrival
    for i in range(n):
        mine = applied.filter(applied.column("agent").to_numpy() == i + 1)
        got = np.column_stack([mine.column("a_v").to_numpy(), mine.column("a_r").to_numpy()])
        np.testing.assert_allclose(got, inputs[: len(got), i], rtol=0, atol=1e-6)


@pytest.fixture(scope="module")
def full_runs():
    return {name: run(scenario(name)) for name in ("slap_sim1_a", "slap_sim2_b")}


def test_sim_1a_meets_the_test_bounds(full_runs):
    """S1-S4, S7 on Sim 1-A, 400 s, seed 1: the §7.2 test bounds."""
    m = full_runs["slap_sim1_a"].summary["metrics"]
    assert m["constraint_violation_max"] <= 1e-6 and m["distance_violations"] == 0
    assert m["pos_err_mean_tail"] < 0.5 and m["pos_err_t100"] < 3.0
    assert m["max_distance"] < 100.0 and m["mean_speed"] > 2.5
    assert m["revolutions"] >= 3.0 and m["gamma_same_sign_fraction"] >= 0.8
    assert m["logdet_gap_max"] < 0.05 and m["mpc_failures"] == 0


def test_sim_2b_meets_the_test_bounds(full_runs):
    """S1-S3, S5-S7 on Sim 2-B, 400 s, seed 1: the §7.2 test bounds, gentler than Sim 1-A."""
    m = full_runs["slap_sim2_b"].summary["metrics"]
    assert m["constraint_violation_max"] <= 1e-6 and m["distance_violations"] == 0
    assert m["pos_err_mean_tail"] < 2.0 and m["pos_err_t100"] < 5.0
    assert m["vel_err_mean_tail"] < 0.25
    assert m["max_distance"] < 100.0 and m["mean_speed"] < 1.0 and m["mean_abs_r"] < 0.05
    assert m["beta_dev_mean_deg"] < 10.0 and m["logdet_gap_max"] < 0.05
    assert m["mean_abs_r"] < full_runs["slap_sim1_a"].summary["metrics"]["mean_abs_r"]


# Seed 2 of Sim 2-B, 42 s: target 1's prior (-25, -20) lies across the trackers' line from the
# truth (5, -5); the step at t = 40 s is the last acted on.
SEED_2 = ["horizon=42", "slap.report.tail_start=20", "slap.report.t_check=40"]
SEED_2 += ["slap.report.encircle_start=20"]


def test_the_gaussian_sum_start_resolves_the_mirror_point_the_plain_ekf_keeps():
    """Sim 2-B, seed 2 (spec 05 §7.2 S3): with the scenario's Gaussian-sum start PosErr(40 s)
    (both targets) < 2 m and the mixture of each target settled to one EKF by then; with the
    plain EKF (``points: 1``) target 1 stays near the mirror intersection, PosErr(40 s) > 20 m."""
    sc = scenario("slap_sim2_b", *SEED_2, seed=2)
    assert sc.params.ekf.gaussian_sum.points > 1
    result = run(sc)
    assert result.summary["metrics"]["pos_err_t100"] < 2.0
    records = result.records
    centre = records.filter(records.column("agent").to_numpy() == 3)
    last = centre.filter(centre.column("step").to_numpy() == 20)
    assert last.column("components_1").to_pylist() == last.column("components_2").to_pylist() == [1]
    plain = run(scenario("slap_sim2_b", *SEED_2, "slap.ekf.gaussian_sum.points=1", seed=2))
    assert plain.summary["metrics"]["pos_err_t100"] > 20.0


def test_the_acoustic_channel_degrades_gracefully():
    """0.5-2.5 s delays, 10 % loss, a 1.5 s deadline: reports late and lost, commands late and
    lost, S1 kept by the trackers' limits, the estimate still converges."""
    m = run(scenario("slap_sim1_a_acoustic")).summary["metrics"]
    assert m["constraint_violation_max"] <= 1e-6
    assert min(m["late_reports"], m["lost_reports"], m["late_commands"], m["lost_commands"]) > 0
    assert m["late_reports"] > 0.3 * m["mpc_solves"]
    assert m["pos_err_mean_tail"] < 1.0


def test_an_ocp_failing_every_start_keeps_the_run_on_the_shifted_plan(monkeypatch):
    """Every solve fails: the run goes on (the plans shifted, then m = 0), failures counted."""
    failed = SlapMpcSolution(None, False, math.nan, 0, 1.0, 0)
    monkeypatch.setattr(SlapMpc, "solve", lambda self, *args, **kw: failed)
    m = run(scenario("slap_sim1_a", *SHORT)).summary["metrics"]
    assert m["mpc_failures"] == m["mpc_solves"] >= 31
    assert m["constraint_violation_max"] <= 1e-6


def test_info_prints_the_bounds_and_residuals(capsys):
    """etcsim info: per target the optimal ln det over the run's K steps and the residuals."""
    assert cli.main(["info", str(SCENARIOS / "slap_sim2_a.yaml"), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["steps"] == 200 and len(report["targets"]) == 2
    # Model A, two trackers at the surface: S = 2 - c1 - c2 with c = (dz / 100)^2, k = 200.
    # (E1) at t = 0: max_i |s_i - (1 - c_i)|, s_i = h_i^2 / (h_i^2 + dz^2) for the horizontal
    # distance h_i of tracker i from the target's start.
    trackers = np.array([[-50.0, 0.0], [40.0, -30.0]])
    for target, dz, start in zip(
        report["targets"], (5.0, 8.0), ([5.0, -5.0], [0.0, 0.0]), strict=True
    ):
        scale = (2 - 2 * (dz / 100) ** 2) * 200 / (2 * 0.25)
        assert target["bound_log_det"] == pytest.approx(2 * math.log(scale), rel=1e-12)
        h2 = np.sum((trackers - start) ** 2, axis=1)
        e1 = np.max(np.abs(h2 / (h2 + dz**2) - (1 - (dz / 100) ** 2)))
        assert target["residual_e1"] == pytest.approx(e1, rel=1e-9)


def test_same_seed_runs_write_byte_identical_records(tmp_path):
    """records.parquet holds no wall-clock time: two runs of one seed write the same bytes;
    the solve times are in summary.json alone (README, run folder)."""
    from etcsim import api

    short = {"horizon": 10.0, "slap.report.tail_start": 0, "slap.report.t_check": 2}
    short["slap.report.encircle_start"] = 0
    folders = [tmp_path / name for name in ("first", "second")]
    runs = [api.run("slap_sim1_a", overrides=short, out=folder) for folder in folders]
    assert "solve_ms" not in runs[0].records.column_names
    tables = [(folder / "records.parquet").read_bytes() for folder in folders]
    assert tables[0] == tables[1]
    assert runs[0].summary["metrics"]["mpc_solve_ms_median"] > 0
