"""Issue 22, DEC chapter: pi_self = 1, settle times that never happen, and the graph assumption.

The bad-input refusals (``dec.dekf: null``, absurd magnitudes, substeps bounded by work, graphs
that are not strongly connected) are cases of the one table in
``tests/scenario/test_bad_input.py``.
"""

import json
import math

import numpy as np
import pyarrow.parquet as pq
import pytest

from etcsim import cli
from etcsim.dec.dekf import DekfNode, DekfSettings
from etcsim.dec.mechanism import _last_exceedance
from etcsim.estimation.gaussian import Estimate, from_information
from etcsim.estimation.motion import transition
from etcsim.runner import simulate as run
from tests.conftest import SCENARIOS, scenario

SHORT = ["horizon=20", "dec.report.tail=10", "dec.report.after=0", "dec.report.rate_after=0"]
COORD = ["horizon=20", "dec.report.tail=10", "dec.report.after=0", "dec.report.rate_after=0"]


def _node(pi_self: float, mode: str = "periodic") -> DekfNode:
    settings = DekfSettings(
        period=2.0,
        transition=transition(2.0, 2, 1),
        noise=np.diag([1e-2, 1e-2, 1e-3, 1e-3]),
        v=0.1,
        pi_self=pi_self,
        fusion_delay=0.0,
        range_std=0.5,
        depth_offset=0.0,
        mode=mode,
        threshold=(lambda t: 0.0) if mode == "etc" else None,
    )
    prior = Estimate(0.0, np.array([-20.0, -15.0, -0.5, 0.5]), np.diag([250, 150, 0.5, 0.5]))
    return DekfNode(0, [1], prior, settings, 2)


@pytest.mark.parametrize("mode", ["periodic", "etc"])
def test_pi_self_one_fuses_the_local_density_alone(mode):
    """pi^[i,i] = 1: the fused estimate is the tracker's own corrected density, bit for bit,
    though the neighbour's pair arrived in time (and is counted neither late nor missing)."""
    node, other = _node(1.0, mode), _node(0.5, mode)
    own, _ = node.correct(0, 40.0, np.array([0.0, -50.0]))
    pair, _ = other.correct(0, 55.0, np.array([30.0, 20.0]))
    assert not node.receive(1, 0, pair)
    estimate, fused = node.fuse(0)
    local = from_information(own)
    assert fused == 0 and node.counts == {"late": 0, "missing": 0}
    np.testing.assert_array_equal(estimate.mean, local.mean)
    np.testing.assert_array_equal(estimate.cov, local.cov)


@pytest.mark.parametrize("name", ["dec_2d_3", "dec_2d_3_etc"])
def test_pi_self_one_runs_with_finite_results(name):
    """``dec.dekf.pi_self: 1.0``, inside the documented (0, 1], runs to the horizon: every fusion
    uses one pair (its own) and every metric is finite."""
    result = run(scenario(name, *SHORT, "dec.dekf.pi_self=1.0"))
    records = result.records
    hooks = records.column("hook").to_numpy(zero_copy_only=False)
    assert set(records.column("fused").to_numpy()[hooks == "late_tick"].tolist()) == {1.0}
    metrics = result.summary["metrics"]
    numbers = [v for v in metrics.values() if isinstance(v, float)]
    assert numbers and all(math.isfinite(v) for v in numbers), metrics


def test_last_exceedance_is_nan_when_the_error_never_settles():
    """From when values < threshold for good: 0 if always, the next grid time after the last
    exceedance, NaN if the last sample is still at or above it (never the horizon)."""
    t = np.arange(5.0)
    assert _last_exceedance(t, np.array([0.1, 0.1, 0.1, 0.1, 0.1]), 1.0) == 0.0
    assert _last_exceedance(t, np.array([3.0, 2.0, 0.5, 0.1, 0.1]), 1.0) == 2.0
    assert math.isnan(_last_exceedance(t, np.array([3.0, 2.0, 0.5, 0.1, 1.0]), 1.0))


def test_a_settle_time_that_never_happened_is_null(tmp_path, capsys):
    """||x-tilde|| never below 1 micrometre: xtilde_settle_time is JSON null, in the metrics and
    in each tracker's entry; coord_settle_time likewise with a threshold of 1e-12 rad."""
    out = tmp_path / "run"
    args = ["run", str(SCENARIOS / "dec_2d_3.yaml"), "--out", str(out)]
    for item in [*SHORT, "dec.report.settle_xtilde=1e-6", "dec.report.settle_coord=1e-12"]:
        args += ["--set", item]
    assert cli.main(args) == 0, capsys.readouterr().err
    text = (out / "summary.json").read_text()
    assert "NaN" not in text
    summary = json.loads(text)
    assert summary["metrics"]["xtilde_settle_time"] is None
    assert summary["metrics"]["coord_settle_time"] is None
    assert all(agent["xtilde_settle_time"] is None for agent in summary["agents"].values())
    assert summary["metrics"]["xtilde_tail_mean"] > 0.0


def test_sweep_summary_builds_with_a_null_settle_time(tmp_path, capsys):
    """A sweep whose points settle or not: the summary table holds a float column with nulls."""
    out = tmp_path / "sweep"
    args = ["sweep", str(SCENARIOS / "dec_coordination_2d.yaml"), "--out", str(out)]
    args += ["--grid", "dec.report.settle_coord=1.0e-12,0.2", "--workers", "1"]
    for item in COORD:
        args += ["--set", item]
    assert cli.main(args) == 0, capsys.readouterr().err
    table = pq.read_table(out / "summary.parquet")
    column = table.column("coord_settle_time")
    assert column.null_count == 1 and str(column.type) == "double"
    assert column.to_pylist()[1] > 0.0


@pytest.mark.parametrize("name", ["dec_2d_3", "dec_coordination_2d"])
def test_graph_not_strongly_connected_is_refused_as_by_the_other_models(capsys, name):
    """Tracker 3 is never heard in 1 <-> 2, 1 -> 3: refused at validation with the message the
    consensus models give (spec 06 §1.4 assumes a strongly connected graph)."""
    edges = "graph.edges=[[1, 2], [2, 1], [1, 3]]"
    assert cli.main(["validate", str(SCENARIOS / f"{name}.yaml"), "--set", edges]) == 2
    dec = capsys.readouterr().err.strip()
    other = ["validate", str(SCENARIOS / "rendezvous.yaml")]
    other += ["--set", "graph={edges: [[1, 2], [2, 3], [3, 4]], directed: true}"]
    assert cli.main(other) == 2
    rendezvous = capsys.readouterr().err.strip()
    assert len(dec.splitlines()) == 1
    assert dec.split(": graph: ")[1] == rendezvous.split(": graph: ")[1]
    assert "strongly connected" in dec


def test_a_strongly_connected_graph_other_than_the_cycle_is_accepted(capsys):
    """The complete digraph on three trackers (two in-neighbours each) still validates."""
    edges = "graph.edges=[[1, 2], [2, 1], [2, 3], [3, 2], [1, 3], [3, 1]]"
    assert cli.main(["validate", str(SCENARIOS / "dec_2d_3.yaml"), "--set", edges]) == 0
