"""The ``dec`` model end to end: the §10.2 bands of S2D-1, S2D-3, S3D-1 and S3D-3 (spec 06) on
two seeds, the counts, the epoch records, the attitude, and one-line errors."""

import numpy as np
import pytest

from etcsim import cli
from etcsim.analysis.metrics import scalar_matrix, signal_matrix
from etcsim.errors import FilterDivergence
from etcsim.runner import simulate as run
from tests.conftest import SCENARIOS, scenario

# The rule: the first two of the acceptance seeds 10-19 (tools/acceptance/dec.py runs all ten).
# Seed 11 is the one S3D-1 run of the ten whose ||x~|| exceeds 8 m after 100 s (8.41 m when
# measured), which the 9-of-10 rule of spec 06 §10.2 allows: on two seeds that rule cannot be
# checked, so `test_s3d_1_bands` holds each run to the worst value the acceptance measured.
SEEDS = (10, 11)
S3D_1_WORST_AFTER = 8.5  # m: the acceptance's worst seed (11) at 8.41 m, spec 06 §10.2
NAMES = ("dec_2d_1", "dec_2d_3", "dec_3d_1", "dec_3d_3")


@pytest.fixture(scope="module")
def runs():
    return {(name, seed): run(scenario(name, seed=seed)) for name in NAMES for seed in SEEDS}


def _metrics(runs, name):
    return [runs[(name, seed)].summary["metrics"] for seed in SEEDS]


def _agents(runs, name, metric):
    """The per-tracker values of `metric`, one list per seed."""
    out = []
    for seed in SEEDS:
        agents = runs[(name, seed)].summary["agents"]
        out.append([agents[k][metric] for k in sorted(agents)])
    return out


def test_s2d_1_bands(runs):
    """S2D-1: ||x~|| < 3 m for t >= 160 s, tail mean <= 1.2 m, ||p - q|| in [28.5, 31.8] m."""
    for m in _metrics(runs, "dec_2d_1"):
        assert m["xtilde_max_after"] < 3.0
        assert m["xtilde_tail_mean"] <= 1.2
        assert 28.5 <= m["range_tail_min"] and m["range_tail_max"] <= 31.8


def test_s2d_3_bands(runs):
    """S2D-3: every line of spec 06 §10.2, each tracker."""
    for m in _metrics(runs, "dec_2d_3"):
        assert m["xtilde_settle_time"] <= 30.0
        assert m["xtilde_tail_mean"] <= 0.6
        assert m["xtilde_max_after"] <= 1.3
        assert m["e_tail_mean"] <= 0.7
        assert 28.8 <= m["range_tail_min"] and m["range_tail_max"] <= 31.2
        assert m["coord_settle_time"] <= 30.0
        assert m["coord_err_tail"] <= 0.03
        assert m["gamma_dot_dev_mean"] <= 0.005
        assert m["tail_angle_dev_deg"] <= 6.0
        assert m["pos_cov_sqrt_lmax_spread"] <= 0.05
    for three, one in zip(_metrics(runs, "dec_2d_3"), _metrics(runs, "dec_2d_1"), strict=True):
        assert three["pos_cov_sqrt_lmax_final"] <= 0.7 * one["pos_cov_sqrt_lmax_final"]


def test_s3d_1_bands(runs):
    """S3D-1: tail mean <= 3.0, ||p - q|| in [78, 98] m, and ||x~|| for t >= 100 s below 8 m
    on nine seeds of ten (spec 06 §10.2): each run below the worst the acceptance measured."""
    for m in _metrics(runs, "dec_3d_1"):
        assert m["xtilde_tail_mean"] <= 3.0
        assert m["xtilde_max_after"] < S3D_1_WORST_AFTER
        assert 78.0 <= m["range_tail_min"] and m["range_tail_max"] <= 98.0


def test_s3d_3_bands_and_the_gain_over_one_tracker(runs):
    """S3D-3: the §10.2 lines, and N = 3 beats N = 1 on the tail error and the covariance."""
    for m in _metrics(runs, "dec_3d_3"):
        assert 78.0 <= m["range_tail_min"] and m["range_tail_max"] <= 98.0
        assert m["xtilde_tail_mean"] <= 2.5
        assert m["xtilde_max_after"] <= 6.0
        assert m["coord_settle_time"] <= 25.0
        assert m["coord_err_tail"] <= 0.04
        assert m["pos_cov_sqrt_lmax_spread"] <= 0.10
    three, one = _metrics(runs, "dec_3d_3"), _metrics(runs, "dec_3d_1")
    assert np.median([m["xtilde_tail_mean"] for m in three]) < np.median(
        [m["xtilde_tail_mean"] for m in one]
    )
    for a, b in zip(three, one, strict=True):
        assert a["pos_cov_sqrt_lmax_final"] < b["pos_cov_sqrt_lmax_final"]


def test_counts_include_the_initial_broadcasts(runs):
    """226 DEKF epochs (k = 0..225) and 4501 coord messages (t = 0, 0.1, .., 450) per tracker,
    the totals equal to the per-kind broadcast totals; a lone tracker sends nothing."""
    summary = runs[("dec_2d_3", SEEDS[0])].summary
    m, totals = summary["metrics"], summary["totals"]
    assert (m["dekf_broadcasts"], m["coord_broadcasts"]) == (3 * 226, 3 * 4501)
    assert (totals["broadcasts_dekf"], totals["broadcasts_coord"]) == (3 * 226, 3 * 4501)
    assert summary["agents"]["2"]["broadcasts_dekf"] == 226
    assert (m["dekf_late"], m["dekf_missing"], totals["stale"]) == (0, 0, 0)
    lone = runs[("dec_2d_1", SEEDS[0])].summary
    assert lone["totals"]["broadcasts"] == 0 and lone["metrics"]["dekf_broadcasts"] == 0


def test_per_tracker_metrics_are_in_the_agent_entries(runs):
    """Each scalar metric is the maximum over the trackers' own values."""
    result = runs[("dec_2d_3", SEEDS[0])]
    for name in ("xtilde_tail_mean", "e_tail_mean", "pos_cov_sqrt_lmax_final"):
        values = _agents(runs, "dec_2d_3", name)[0]
        assert len(values) == 3 and result.summary["metrics"][name] == max(values)


def test_records_carry_the_fused_covariance_per_epoch(runs):
    """One fusion record per tracker and epoch k = 0..224 (the epoch at the horizon itself is
    sampled and sent, but its fusion falls after the run's end), with P_k|k symmetric positive
    definite and pos_sd_max the root of its largest position eigenvalue."""
    records = runs[("dec_3d_3", SEEDS[0])].records
    fused = records.filter(records.column("hook").to_numpy(zero_copy_only=False) == "late_tick")
    agent = fused.column("agent").to_numpy()
    epoch = fused.column("epoch").to_numpy()
    for i in (1, 2, 3):
        assert np.array_equal(epoch[agent == i], np.arange(100))
    P = np.stack([fused.column(f"P_{k}").to_numpy() for k in range(1, 37)], axis=1)
    P = P.reshape(-1, 6, 6)
    np.testing.assert_allclose(P, P.transpose(0, 2, 1), atol=1e-12)
    assert np.linalg.eigvalsh(P).min() > 0
    sd = np.sqrt(np.linalg.eigvalsh(P[:, :3, :3])[:, -1])
    np.testing.assert_allclose(fused.column("pos_sd_max").to_numpy(), sd, rtol=1e-12)


def test_the_3d_attitude_stays_a_rotation(runs):
    """R re-orthonormalised at every hook: ||R^T R - I|| stays at the integrator's level."""
    result = runs[("dec_3d_3", SEEDS[0])]
    _, R = signal_matrix(result.signals, "R", 3)
    R = R.reshape(R.shape[0], 3, 3, 3)
    gap = np.linalg.norm(np.einsum("knji,knjl->knil", R, R) - np.eye(3), axis=(2, 3))
    assert gap.max() < 1e-5
    assert np.abs(np.linalg.det(R) - 1).max() < 1e-5


SHORT = ["horizon=40", "dec.report.tail=20", "dec.report.after=0", "dec.report.rate_after=0"]


def _fused(result):
    records = result.records
    rows = records.filter(records.column("hook").to_numpy(zero_copy_only=False) == "late_tick")
    return rows.column("fused").to_numpy()


def test_lost_pairs_are_missing_at_the_deadline_and_the_weights_renormalised():
    """30 % Bernoulli loss: each lost pair is missing at its epoch's deadline, where the tracker
    fuses its own pair with weight 1 (the pi weights renormalised over the pairs present)."""
    result = run(scenario("dec_2d_3", *SHORT, "channel.loss={model: bernoulli, p: 0.3}"))
    m, totals = result.summary["metrics"], result.summary["totals"]
    fused = _fused(result)
    lost = int(
        np.sum(
            result.events.column("msg_kind").to_numpy(zero_copy_only=False)[
                result.events.column("kind").to_numpy(zero_copy_only=False) == "drop"
            ]
            == "dekf"
        )
    )
    assert lost > 0 and m["dekf_missing"] == lost and m["dekf_late"] == 0
    assert np.sum(fused == 1) == lost and set(fused.tolist()) == {1.0, 2.0}
    assert totals["drops"] > 0 and m["xtilde_tail_mean"] < 5.0


def test_pairs_after_their_deadline_are_late_and_dropped():
    """A 0.5 s delay with tau_f = 0.2 s: every neighbour's pair arrives after the deadline of its
    epoch (late, not fused); with tau_f = 0.6 s every one is in time."""
    delayed = ["channel.delay={model: constant, value: 0.5}"]
    late = run(scenario("dec_2d_3", *SHORT, *delayed, "dec.fusion_delay=0.2"))
    # Epochs 0..19 are fused (t_20 + 0.2 s is after the horizon), each without its neighbour's
    # pair, which arrives 0.3 s after the deadline; epoch 20's arrives after the horizon.
    m = late.summary["metrics"]
    assert (m["dekf_late"], m["dekf_missing"]) == (3 * 20, 3 * 20)
    assert set(_fused(late).tolist()) == {1.0}
    on_time = run(scenario("dec_2d_3", *SHORT, *delayed, "dec.fusion_delay=0.6"))
    m = on_time.summary["metrics"]
    assert (m["dekf_late"], m["dekf_missing"]) == (0, 0)
    assert set(_fused(on_time).tolist()) == {2.0}


def test_seeds_reproduce_and_differ():
    a, b = (run(scenario("dec_2d_3", *SHORT, "horizon=20", seed=3)) for _ in range(2))
    c = run(scenario("dec_2d_3", *SHORT, "horizon=20", seed=4))
    assert a.signals.equals(b.signals) and not a.signals.equals(c.signals)
    assert a.records.column_names == b.records.column_names
    for name in a.records.column_names:  # NaN where a record lacks a value: equal as arrays
        np.testing.assert_array_equal(a.records.column(name), b.records.column(name))


def test_a_filter_losing_definiteness_stops_the_run(monkeypatch, capsys, tmp_path):
    """One line naming the tracker, the epoch and the instant, exit 1, no run folder."""
    from etcsim.dec import dekf

    monkeypatch.setattr(dekf, "predict_information", _broken_prediction)
    out = tmp_path / "run"
    args = ["run", str(SCENARIOS / "dec_2d_1.yaml"), "--out", str(out), "--set", "horizon=10"]
    short = ["--set", "dec.report.tail=10", "--set", "dec.report.after=0"]
    assert cli.main([*args, *short, "--set", "dec.report.rate_after=0"]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: filter 'dekf epoch 0' of agent 1 failed at t=0 s:")
    assert len(err.splitlines()) == 1 and not out.exists()
    with pytest.raises(FilterDivergence):
        run(
            scenario(
                "dec_2d_1",
                "horizon=10",
                "dec.report.tail=10",
                "dec.report.after=0",
                "dec.report.rate_after=0",
            )
        )


def _broken_prediction(fused, transition, noise, dt):
    from etcsim.estimation.gaussian import Information

    return Information(fused.t + dt, fused.vector, -fused.matrix)


def test_periodic_coord_messages_approach_the_oracle_network():
    """dec_coordination with coord messages every 0.1 s through the channel: the disagreement
    decays as the oracle's e^(-0.3 t) to within 2 % over 30 s, and one message per tracker goes
    out at t = 0 and every 0.1 s."""
    short = ["horizon=30", "dec.report.tail=10", "dec.report.after=0", "dec.report.rate_after=0"]
    result = run(scenario("dec_coordination_2d", *short, "dec.coordination.mode=periodic"))
    t, gamma = scalar_matrix(result.signals, "gamma", 3)
    xi = np.linalg.norm(gamma - gamma.mean(axis=1, keepdims=True), axis=1)
    np.testing.assert_allclose(xi / (np.exp(-0.3 * t) * xi[0]), 1.0, rtol=0.02)
    assert result.summary["metrics"]["coord_broadcasts"] == 3 * 301
