"""Chapter 6 (2 of 2): the KLD-triggered DEKF and event-triggered coordination (spec 06 §6).

U6 (g = 0 is the periodic DEKF), U7 (h = 0 sends at every check), D6 (the invariants in every
event-triggered run), the E2D-3 and E3D-3 bands of §10.2 and the literal 2-D bounds on two
seeds, late replicas, the lossy channel and one-line errors.
"""

from collections import Counter

import numpy as np
import pytest

from etcsim import cli
from etcsim.analysis.metrics import broadcast_times
from etcsim.dec.dekf import DekfNode, DekfSettings, predict_information
from etcsim.estimation.gaussian import Estimate
from etcsim.estimation.motion import substep_noise, transition
from etcsim.runner import simulate as run
from tests.conftest import SCENARIOS, scenario

SEEDS = (10, 12)
NAMES = ("dec_2d_3_etc", "dec_3d_3_etc", "dec_2d_3_etc_thesis")
SHORT = ["horizon=40", "dec.report.tail=20", "dec.report.after=0", "dec.report.rate_after=0"]


@pytest.fixture(scope="module")
def runs():
    return {(name, seed): run(scenario(name, seed=seed)) for name in NAMES for seed in SEEDS}


def _per_tracker(result, name):
    agents = result.summary["agents"]
    return [agents[k][name] for k in sorted(agents)]


def test_u6_a_zero_kld_threshold_is_the_periodic_dekf():
    """U6: g = 0 sends every epoch and gives the periodic DEKF's trajectories (1e-12)."""
    periodic = run(scenario("dec_2d_3", *SHORT))
    zero = run(
        scenario(
            "dec_2d_3",
            *SHORT,
            "dec.dekf.mode=etc",
            "dec.dekf.threshold={kind: exp_decay, c0: 0.0, c1: 0.0}",
        )
    )
    for name in ("p_1", "p_2", "q_hat_1", "v_hat_2", "gamma", "e_gamma", "xtilde"):
        np.testing.assert_allclose(
            zero.signals.column(name).to_numpy(),
            periodic.signals.column(name).to_numpy(),
            rtol=0,
            atol=1e-12,
        )
    m = zero.summary["metrics"]
    assert m["dekf_broadcasts"] == 3 * 21 and m["dekf_savings"] == 0.0
    assert _per_tracker(zero, "broadcasts_dekf") == [21, 21, 21]


@pytest.mark.parametrize("model", ["dec_coordination_2d", "dec_2d_3_etc"])
def test_u7_a_zero_coordination_threshold_fires_at_every_check(model):
    """U7: h = 0 with checks every 0.1 s: a broadcast at t = 0 and at every check instant."""
    horizon = 5.0
    result = run(
        scenario(
            model,
            f"horizon={horizon}",
            "dec.report.tail=5",
            "dec.report.after=0",
            "dec.report.rate_after=0",
            "dec.coordination.mode=etc",
            "dec.coordination.threshold={kind: exp_decay, c0: 0.0}",
            "monitoring={mode: sampled, Ts: 0.1}",
        )
    )
    kinds = result.events.column("msg_kind").to_numpy(zero_copy_only=False)
    coord = result.events.filter(kinds == "coord")
    for sent in broadcast_times(coord, 3):
        np.testing.assert_allclose(sent, np.arange(51) * 0.1, atol=1e-9)


def test_d6_invariants_hold_in_every_event_triggered_run(runs):
    """D6: |gamma-tilde| <= h + 0.03 on the output grid (it holds to the root finder's
    tolerance), and after every trigger step delta < g or the replica was just reset."""
    for result in runs.values():
        m = result.summary["metrics"]
        assert m["gamma_error_excess_max"] <= 1e-6
        assert m["kld_excess_max"] < 0.0
        records = result.records
        rows = ~np.isnan(records.column("g").to_numpy())
        delta = records.column("delta").to_numpy()[rows]
        g = records.column("g").to_numpy()[rows]
        sent = records.column("sent").to_numpy()[rows] == 1.0
        assert np.all(sent | (delta < g)) and np.all(~sent | np.isnan(delta) | (delta >= g))
        assert result.summary["totals"]["violations"] == 0


def test_e2d_3_bands(runs):
    """E2D-3 of spec 06 §10.2, per tracker where the band is per tracker."""
    for seed in SEEDS:
        result = runs[("dec_2d_3_etc", seed)]
        m = result.summary["metrics"]
        assert all(8 <= c <= 45 for c in _per_tracker(result, "broadcasts_dekf"))
        assert all(c <= 15 for c in _per_tracker(result, "broadcasts_coord"))
        assert m["dekf_savings"] >= 0.80 and m["coord_savings"] >= 0.996
        assert m["xtilde_tail_mean"] <= 1.5 and m["xtilde_max_after"] <= 7.0
        assert 27.0 <= m["range_tail_min"] and m["range_tail_max"] <= 33.0
        assert m["coord_err_tail"] <= 0.16 and m["coord_err_after"] <= 0.25


def test_e3d_3_bands(runs):
    """E3D-3 of spec 06 §10.2."""
    for seed in SEEDS:
        result = runs[("dec_3d_3_etc", seed)]
        m = result.summary["metrics"]
        assert all(8 <= c <= 30 for c in _per_tracker(result, "broadcasts_dekf"))
        assert all(c <= 10 for c in _per_tracker(result, "broadcasts_coord"))
        assert m["dekf_savings"] >= 0.70
        assert m["xtilde_tail_mean"] <= 3.5 and m["xtilde_max_after"] <= 9.0
        assert m["coord_err_tail"] <= 0.16
        assert 78.0 <= m["range_tail_min"] and m["range_tail_max"] <= 98.0


def test_the_literal_2d_set_meets_its_bounds(runs):
    """The thesis-literal 2-D set (V = 10, M = 1, g of (6.80)): tail <= 1.2 m, 10-50 DEKF
    broadcasts per tracker (the issue's bounds from an independent prototype)."""
    for seed in SEEDS:
        result = runs[("dec_2d_3_etc_thesis", seed)]
        assert result.summary["metrics"]["xtilde_tail_mean"] <= 1.2
        assert all(10 <= c <= 50 for c in _per_tracker(result, "broadcasts_dekf"))


def test_records_carry_delta_and_g_per_epoch_and_tracker(runs):
    """One trigger record per tracker and epoch k = 0..225: delta (NaN at k = 0, where the
    first broadcast is unconditional), g(t_k) = 1.5 + 7.5 e^(-0.05 t_k) and the decision."""
    records = runs[("dec_2d_3_etc", SEEDS[0])].records
    rows = ~np.isnan(records.column("g").to_numpy())
    agent = records.column("agent").to_numpy()[rows]
    epoch = records.column("epoch").to_numpy()[rows]
    g = records.column("g").to_numpy()[rows]
    for i in (1, 2, 3):
        assert np.array_equal(epoch[agent == i], np.arange(226))
    np.testing.assert_allclose(g, 1.5 + 7.5 * np.exp(-0.05 * 2.0 * epoch), rtol=1e-12)
    first = epoch == 0
    assert np.all(np.isnan(records.column("delta").to_numpy()[rows][first]))
    assert np.all(records.column("sent").to_numpy()[rows][first] == 1.0)


def _settings():
    return DekfSettings(
        period=2.0,
        transition=transition(2.0, 2, 1),
        noise=substep_noise(1e-3 * np.diag([1, 1, 0.1, 0.1]), 2.0, 0.1, 2, 1),
        v=0.1,
        pi_self=0.5,
        fusion_delay=0.0,
        range_std=0.5,
        depth_offset=0.0,
        mode="etc",
        threshold=lambda t: 1.5 + 7.5 * np.exp(-0.05 * t),
    )


def test_a_late_pair_rebuilds_the_senders_replica_exactly():
    """Spec 06 §7: a pair stamped k_l fused late resets the receiver's replica to the pair
    propagated open loop to the next epoch fused, which is the sender's own replica."""
    prior = Estimate(0.0, [-20.0, -15.0, -0.5, 0.5], np.diag([250.0, 150.0, 0.5, 0.5]))
    sender = DekfNode(0, [1], prior, _settings(), 2)
    receiver = DekfNode(1, [0], prior, _settings(), 2)
    pair, _ = sender.correct(0, 25.0, np.array([0.0, -50.0]))
    receiver.correct(0, 30.0, np.array([30.0, 20.0]))
    for node in (sender, receiver):
        node.fuse(0)  # the pair misses epoch 0's deadline at the receiver
    for k in (1, 2):
        for node, y, p in ((sender, 24.0, [1.0, -49.0]), (receiver, 29.0, [29.0, 21.0])):
            node.correct(k, y, np.array(p))
            node.fuse(k)
    assert receiver.receive(0, 0, pair)  # late: reset to the pair propagated to epoch 3
    mine, theirs = sender.replicas[0], receiver.replicas[0]
    np.testing.assert_allclose(theirs.matrix, mine.matrix, rtol=1e-12)
    np.testing.assert_allclose(theirs.vector, mine.vector, rtol=1e-12)
    assert theirs.t == pytest.approx(6.0)
    assert receiver.receive(0, 0, pair) and receiver.counts["late"] == 2  # older: ignored
    assert receiver.replicas[0] is theirs
    expected = predict_information(
        predict_information(
            predict_information(pair, _settings().transition, _settings().noise, 2.0),
            _settings().transition,
            _settings().noise,
            2.0,
        ),
        _settings().transition,
        _settings().noise,
        2.0,
    )
    np.testing.assert_allclose(theirs.matrix, expected.matrix, rtol=1e-12)


def test_the_lossy_channel_reports_late_lost_and_stale_messages_per_kind():
    """dec_2d_3_etc_lossy (0-1 s delays, 20 % loss, tau_f = 0.5 s): some DEKF pairs late, some
    lost, every kind counted, and the estimate stays bounded."""
    result = run(
        scenario(
            "dec_2d_3_etc_lossy",
            *SHORT[:1],
            "horizon=120",
            "dec.report.tail=50",
            "dec.report.after=0",
            "dec.report.rate_after=0",
        )
    )
    m = result.summary["metrics"]
    assert m["dekf_late"] > 0 and m["dekf_lost"] > 0
    # Counted again from the event log, row by row in Python, not by the metric's Arrow masks.
    rows = result.events.select(["kind", "msg_kind"]).to_pylist()
    counted = Counter((row["kind"], row["msg_kind"]) for row in rows)
    for kind in ("dekf", "coord"):
        assert m[f"{kind}_lost"] == counted["drop", kind]
        assert m[f"{kind}_stale"] == counted["stale", kind]
    drops = result.summary["totals"]["drops"]
    assert m["dekf_lost"] + m["coord_lost"] == drops
    assert m["xtilde_tail_mean"] < 10.0


def test_a_sweep_zipping_lists_of_different_lengths_is_refused(capsys, tmp_path):
    path = SCENARIOS / "dec_2d_3_etc.yaml"
    args = [
        "sweep",
        str(path),
        "--out",
        str(tmp_path / "s"),
        "--zip",
        "dec.dekf.threshold.c0=0,1.5",
        "--zip",
        "dec.dekf.threshold.c1=0,7.5,15",
    ]
    assert cli.main(args) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    # The command line's lists are blamed, not the file's block (issue 22).
    assert err.startswith("error: <command line>: --zip dec.dekf.threshold.c1: ")
    assert "expected 2 values" in err and "found 3" in err


@pytest.mark.parametrize("name", ["dec_2d_3_etc", "dec_3d_3_etc"])
def test_the_sweep_block_scales_the_kld_threshold_over_seeds_10_to_19(name):
    """The headline chart's block: c0 = 1.5 s and c1 = 7.5 s zipped, s in 0 .. 4."""
    block = scenario(name).sweep
    s = np.array([0.0, 0.25, 0.5, 1.0, 2.0, 4.0])
    np.testing.assert_allclose(block.zip["dec.dekf.threshold.c0"], 1.5 * s)
    np.testing.assert_allclose(block.zip["dec.dekf.threshold.c1"], 7.5 * s)
    assert block.grid is None and block.seeds == "range(10, 20)"
