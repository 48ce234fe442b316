"""Sweeps: grids, executors (process pool and a real Dask LocalCluster), resume, errors."""

import json
import os
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from etcsim import cli
from etcsim.analysis.figures import kept_figures
from etcsim.analysis.metrics import broadcast_times, event_summary
from etcsim.consensus.rendezvous import RENDEZVOUS
from etcsim.errors import ScenarioError
from etcsim.sweeps.figures import draw_sweep
from etcsim.sweeps.grid import SweepPoint, parse_seeds, parse_values
from etcsim.sweeps.runner import summary_table
from tests.conftest import SCENARIOS
from tests.figure_contents import panels

WHERE = ("<command line>", "k")
SMALL = ["--set", "horizon=2.0", "--set", "channel.delay={model: uniform, low: 0.0, high: 0.01}"]


def test_parse_values():
    assert parse_values("1,2.5,abc", WHERE) == [1, 2.5, "abc"]
    np.testing.assert_allclose(parse_values("logspace(-4,-1,4)", WHERE), [1e-4, 1e-3, 1e-2, 1e-1])
    assert parse_values("linspace(0, 1, 3)", WHERE) == [0.0, 0.5, 1.0]
    assert parse_values("range(0, 6, 2)", WHERE) == [0, 2, 4]
    assert parse_values("[1, 2],{model: none}", WHERE) == [[1, 2], {"model": "none"}]
    assert parse_values([0.1, "range(1, 3)"], WHERE) == [0.1, 1, 2]
    with pytest.raises(ScenarioError, match=r"expected logspace\(start, stop, count\)"):
        parse_values("logspace(1, 2)", WHERE)


@pytest.mark.parametrize(
    ("spec", "expected"),
    [
        ("10", 10),
        (3, 3),
        ("10,11,12", [10, 11, 12]),
        ("[10]", [10]),
        ("range(10, 13)", [10, 11, 12]),
        ((5, 6), [5, 6]),
    ],
    ids=["count-text", "count", "commas", "list-text", "range", "list"],
)
def test_seeds_are_a_count_or_explicit(spec, expected):
    """A bare integer is a count of seeds to spawn; anything else is the seeds themselves."""
    assert parse_seeds(spec, WHERE) == expected


@pytest.mark.parametrize(
    ("spec", "expected"),
    [
        ("0", "expected a count >= 1 or explicit seeds, found 0"),
        ("1,-2", "expected seeds that are integers >= 0, found -2"),
        ("1.5,2", "expected seeds that are integers >= 0, found 1.5"),
        ("4,5,4", "expected distinct seeds, found 4 more than once"),
        ("[]", "expected at least one seed, found none"),
    ],
    ids=["zero-count", "negative", "float", "repeated", "empty"],
)
def test_bad_seeds(spec, expected):
    with pytest.raises(ScenarioError, match=f"^error: <command line>: k: {re.escape(expected)}$"):
        parse_seeds(spec, WHERE)


def _sweep(out, *extra):
    args = [
        "sweep",
        str(SCENARIOS / "consensus_six_agents.yaml"),
        "--out",
        str(out),
        "--grid",
        "consensus.threshold.c0=0.001,0.01,0.1",
        "--seeds",
        "2",
        *SMALL,
        *extra,
    ]
    assert cli.main(args) == 0
    return pq.read_table(out / "summary.parquet")


def test_process_pool_and_dask_local_cluster_agree(tmp_path):
    """Three thresholds x two seeds: the same summary.parquet values from both executors; the
    chart plots the seeds' mean per threshold, each histogram panel every positive gap between
    one agent's broadcasts at its threshold."""
    with kept_figures() as kept:
        pool = _sweep(tmp_path / "pool", "--workers", "2")
    dask = _sweep(tmp_path / "dask", "--workers", "2", "--dask", "local")
    assert pool.num_rows == 6
    assert pool.equals(dask)
    assert len(set(pool.column("seed").to_pylist())) == 2
    assert len(set(pool.column("point").to_pylist())) == 6
    for name in ("messages_vs_error.png", "iet_histograms.png", "sweep.json"):
        assert (tmp_path / "pool" / name).is_file()
    figs = {path.name: fig for path, fig in kept.items()}
    (chart,) = panels(figs["messages_vs_error.png"])
    assert (chart.xlabel, chart.ylabel, chart.xscale) == ("xi_norm_max_tail", "broadcasts", "log")
    rows = pool.to_pylist()
    c0s = [0.001, 0.01, 0.1]
    mean = {
        k: [np.mean([r[k] for r in rows if r["consensus.threshold.c0"] == c]) for c in c0s]
        for k in ("xi_norm_max_tail", "broadcasts")
    }
    curve = figs["messages_vs_error.png"].axes[0].lines[0]
    np.testing.assert_allclose(curve.get_xdata(), mean["xi_norm_max_tail"], rtol=1e-12)
    np.testing.assert_allclose(curve.get_ydata(), mean["broadcasts"], rtol=1e-12)
    histograms = figs["iet_histograms.png"].axes
    assert [ax.get_title() for ax in histograms] == [f"consensus.threshold.c0 = {c:g}" for c in c0s]
    for ax, c in zip(histograms, c0s, strict=True):
        gaps = 0
        for r in rows:
            if r["consensus.threshold.c0"] == c:
                events = pq.read_table(tmp_path / "pool" / "points" / r["point"] / "events.parquet")
                gaps += sum(int(np.sum(np.diff(t) > 0)) for t in broadcast_times(events, 6))
        assert sum(bar.get_height() for bar in ax.patches) == gaps
    # Every point has the engine issue's run folder.
    point = tmp_path / "pool" / "points" / pool.column("point")[0].as_py()
    assert {"summary.json", "events.parquet", "signals.parquet", "scenario.resolved.yaml"} <= {
        p.name for p in point.iterdir()
    }


def test_six_agent_trend_in_the_threshold(tmp_path):
    """Spec 02 §9 soft targets: messages non-increasing, tail error non-decreasing in c0."""
    args = [
        "sweep",
        str(SCENARIOS / "consensus_six_agents.yaml"),
        "--out",
        str(tmp_path),
        "--grid",
        "consensus.threshold.c0=logspace(-4,-1,4)",
        "--workers",
        "2",
    ]
    assert cli.main(args) == 0
    rows = sorted(
        pq.read_table(tmp_path / "summary.parquet").to_pylist(),
        key=lambda r: r["consensus.threshold.c0"],
    )
    counts = [r["broadcasts"] for r in rows]
    tail = [r["xi_norm_max_tail"] for r in rows]
    print(f"\nc0 sweep: broadcasts {counts}, tail error {np.round(tail, 5).tolist()}")
    assert all(a >= b for a, b in zip(counts, counts[1:], strict=False))
    assert all(a <= b for a, b in zip(tail, tail[1:], strict=False))


@pytest.mark.timeout(600)  # the killed sweep must have finished two of its points
def test_killed_sweep_resumes_with_only_the_missing_points(tmp_path, capsys):
    out = tmp_path / "sweep"
    args = [
        "sweep",
        str(SCENARIOS / "cpf_delay_coordination.yaml"),
        "--out",
        str(out),
        "--grid",
        "cpf.threshold.c0=0.002,0.005,0.01,0.02,0.05",
        "--workers",
        "1",
        "--set",
        "horizon=150",
    ]
    proc = subprocess.Popen(
        [sys.executable, "-m", "etcsim", *args],
        start_new_session=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    done = []
    while len(done) < 2:
        time.sleep(0.2)
        done = list((out / "points").glob("*/summary.json")) if (out / "points").is_dir() else []
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    finished = len(list((out / "points").glob("*/summary.json")))
    assert 2 <= finished < 5, "the sweep was killed part-way"
    assert not (out / "summary.parquet").exists()
    assert cli.main(args) == 0
    line = capsys.readouterr().out
    assert f"({5 - finished} run now, {finished} already done)" in line
    assert pq.read_table(out / "summary.parquet").num_rows == 5
    assert not list((out / "points").glob(".*partial*"))


def test_sweep_block_in_the_scenario_file(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(
        f"extends: {SCENARIOS / 'rendezvous.yaml'}\nname: swept\n"
        "sweep:\n  grid: {rendezvous.threshold.value: 'linspace(0.2, 0.6, 3)'}\n"
    )
    assert cli.main(["sweep", str(path), "--out", str(tmp_path / "o"), "--workers", "1"]) == 0
    table = pq.read_table(tmp_path / "o" / "summary.parquet")
    assert table.column("rendezvous.threshold.value").to_pylist() == [0.2, 0.4, 0.6]
    counts = table.column("broadcasts").to_pylist()
    assert counts[0] > counts[1] > counts[2]
    meta = json.loads((tmp_path / "o" / "sweep.json").read_text())
    assert meta["error_metric"] == "disagreement_final"
    assert cli.main(["plot", str(tmp_path / "o"), "--x", "xi_norm_final"]) == 0


@pytest.mark.parametrize(
    ("grid", "expected"),
    [
        ("rendezvous.threshold.valu=0.1", "rendezvous.threshold.valu: unknown key"),
        ("rendezvous.threshold.value=-1", "rendezvous.threshold.value: expected a value > 0.0"),
        ("rendezvous.threshold.value=logspace(a,b,c)", "expected numbers in logspace"),
        ("nonsense", "--grid nonsense: expected KEY=V1,V2,..."),
        ("seed=10,11,12", "--grid seed: expected seeds in --seeds or sweep.seeds"),
    ],
    ids=["bad-key", "bad-value", "bad-range", "no-equals", "seed"],
)
def test_bad_grid_is_one_line_exit_2(tmp_path, grid, expected):
    out = tmp_path / "o"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "etcsim",
            "sweep",
            str(SCENARIOS / "rendezvous.yaml"),
            "--grid",
            grid,
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2
    line = proc.stderr.strip()
    assert "\n" not in line and line.startswith("error: ") and expected in line, line
    assert not out.exists()


def test_plot_needs_a_sweep_folder(tmp_path, capsys):
    assert cli.main(["plot", str(tmp_path)]) == 2
    assert "expected a sweep folder" in capsys.readouterr().err


RENDEZVOUS_SMALL = [str(SCENARIOS / "rendezvous.yaml"), "--set", "horizon=2.0", "--workers", "1"]


@pytest.mark.parametrize(
    ("args", "block", "expected"),
    [
        (["--zip", "seed=1,2"], "", "<command line>: --zip seed: expected seeds in --seeds"),
        ([], "grid: {seed: [1, 2]}", "s.yaml: sweep.grid.seed: expected seeds in --seeds"),
        ([], "zip: {seed: [1, 2]}", "s.yaml: sweep.zip.seed: expected seeds in --seeds"),
    ],
    ids=["zip-option", "block-grid", "block-zip"],
)
def test_seed_is_not_a_swept_key(tmp_path, capsys, args, block, expected):
    """Seeds swept as a key would be overwritten by the planner: refused, pointing to --seeds."""
    path = tmp_path / "s.yaml"
    path.write_text(f"extends: {SCENARIOS / 'rendezvous.yaml'}\nsweep: {{{block}}}\n")
    assert cli.main(["sweep", str(path), "--out", str(tmp_path / "o"), *args]) == 2
    line = capsys.readouterr().err.strip()
    assert "\n" not in line and expected in line, line
    assert not (tmp_path / "o").exists()


def test_explicit_seeds_are_used_as_given(tmp_path):
    """--seeds 10,11,12 runs three points (no grid needed) with exactly those scenario seeds."""
    out = tmp_path / "o"
    assert cli.main(["sweep", *RENDEZVOUS_SMALL, "--out", str(out), "--seeds", "10,11,12"]) == 0
    table = pq.read_table(out / "summary.parquet")
    assert table.column("seed").to_pylist() == [10, 11, 12]
    assert len(set(table.column("point").to_pylist())) == 3
    for point, seed in zip(table.column("point").to_pylist(), [10, 11, 12], strict=True):
        assert json.loads((out / "points" / point / "summary.json").read_text())["seed"] == seed
    assert json.loads((out / "sweep.json").read_text())["seeds"] == [10, 11, 12]


def test_a_seed_count_spawns_seeds_from_the_root_seed(tmp_path):
    """--seeds 3 keeps the spawned seeds: SeedSequence(root).spawn(3), the same at every point."""
    out = tmp_path / "o"
    grid = ["--grid", "rendezvous.threshold.value=0.4,0.6", "--seed", "7"]
    assert cli.main(["sweep", *RENDEZVOUS_SMALL, *grid, "--out", str(out), "--seeds", "3"]) == 0
    spawned = [int(c.generate_state(1)[0]) for c in np.random.SeedSequence(7).spawn(3)]
    seeds = pq.read_table(out / "summary.parquet").column("seed").to_pylist()
    assert seeds == [*spawned, *spawned]


def test_sweep_block_takes_explicit_seeds(tmp_path):
    """``sweep.seeds`` is a count or the seeds, as --seeds is; --seeds replaces it."""
    path = tmp_path / "s.yaml"
    path.write_text(
        f"extends: {SCENARIOS / 'rendezvous.yaml'}\nhorizon: 2.0\n"
        "sweep: {grid: {rendezvous.threshold.value: [0.5]}, seeds: 'range(20, 22)'}\n"
    )
    args = ["sweep", str(path), "--workers", "1", "--out"]
    assert cli.main([*args, str(tmp_path / "a")]) == 0
    assert pq.read_table(tmp_path / "a" / "summary.parquet").column("seed").to_pylist() == [20, 21]
    assert cli.main([*args, str(tmp_path / "b"), "--seeds", "[5]"]) == 0
    assert pq.read_table(tmp_path / "b" / "summary.parquet").column("seed").to_pylist() == [5]


def test_message_metric_is_the_default_y_axis(tmp_path, monkeypatch):
    """A mechanism's ``message_metric`` goes to sweep.json and onto the y axis of the chart."""
    monkeypatch.setattr(RENDEZVOUS, "message_metric", "deliveries", raising=False)
    out = tmp_path / "o"
    grid = ["--grid", "rendezvous.threshold.value=0.4,0.6"]
    with kept_figures() as kept:
        assert cli.main(["sweep", *RENDEZVOUS_SMALL, *grid, "--out", str(out)]) == 0
    assert json.loads((out / "sweep.json").read_text())["message_metric"] == "deliveries"
    (chart,) = _drawn(kept)["messages_vs_error.png"]
    assert (chart.ylabel, chart.legend) == ("deliveries", ())
    assert chart.lines[0][1] == 2  # one point per threshold


def _drawn(kept: dict) -> dict:
    """The visible panels of each kept figure, by file name."""
    return {path.name: panels(fig) for path, fig in kept.items()}


def _two_kind_events(period: float) -> pa.Table:
    """Agent 1 broadcasts ``tick`` every `period` s and ``even`` every 2 `period` s, 1 s long."""
    t = [k * period for k in range(1, int(1 / period) + 1)]
    rows = [(tk, "tick") for tk in t] + [(tk, "even") for tk in t[1::2]]
    t, kind = zip(*sorted(rows), strict=True)
    n = len(t)
    return pa.table(
        {
            "t": pa.array(t, pa.float64()),
            "kind": pa.array(["broadcast"] * n, pa.string()),
            "agent": pa.array([1] * n, pa.int32()),
            "peer": pa.array([None] * n, pa.int32()),
            "seq": pa.array(range(n), pa.int64()),
            "t_sent": pa.array(t, pa.float64()),
            "msg_kind": pa.array(kind, pa.string()),
            "reason": pa.array([None] * n, pa.string()),
        }
    )


def test_two_message_kinds_in_the_table_and_the_figures(tmp_path):
    """Per-kind totals become summary columns; the IET panels draw one histogram per kind."""
    points, summaries = [], []
    for index, period in enumerate([0.1, 0.2]):
        events = _two_kind_events(period)
        folder = tmp_path / "points" / f"p{index}"
        folder.mkdir(parents=True)
        pq.write_table(events, folder / "events.parquet")
        totals, _ = event_summary(events, 1)
        summaries.append({"totals": totals, "metrics": {"err": period}})
        points.append(SweepPoint(index, {"period": period}, 0, "", f"p{index}"))
    table = summary_table(points, summaries)
    assert table.column("broadcasts_tick").to_pylist() == [10, 5]
    assert table.column("broadcasts_even").to_pylist() == [5, 2]
    pq.write_table(table, tmp_path / "summary.parquet")
    meta = {"scenario": "s", "keys": ["period"], "error_metric": "err"}
    meta["message_metric"] = "broadcasts_tick"
    (tmp_path / "sweep.json").write_text(json.dumps(meta))
    with kept_figures() as kept:
        draw_sweep(tmp_path)
    figs = _drawn(kept)
    (chart,) = figs["messages_vs_error.png"]
    assert (chart.xlabel, chart.ylabel, chart.legend) == ("err", "broadcasts_tick", ())
    assert chart.lines[0][1] == 2  # one point per period
    # One step histogram (one patch) per kind in each period's panel.
    iet = figs["iet_histograms.png"]
    assert [p.title for p in iet] == ["period = 0.1", "period = 0.2"]
    assert all((p.legend, p.patches) == (("even", "tick"), 2) for p in iet)


def test_zipped_keys_are_one_axis_of_the_chart(tmp_path):
    """Keys zipped together vary as one: one curve along the first, not one per value of the
    second (the KLD chart of dec_2d_3_etc zips c0 and c1)."""
    points, summaries = [], []
    for index, period in enumerate([0.1, 0.2, 0.25]):
        events = _two_kind_events(period)
        folder = tmp_path / "points" / f"p{index}"
        folder.mkdir(parents=True)
        pq.write_table(events, folder / "events.parquet")
        totals, _ = event_summary(events, 1)
        summaries.append({"totals": totals, "metrics": {"err": period}})
        values = {"period": period, "twice": 2 * period}
        points.append(SweepPoint(index, values, 0, "", f"p{index}"))
    pq.write_table(summary_table(points, summaries), tmp_path / "summary.parquet")
    meta = {"scenario": "s", "keys": ["period", "twice"], "zipped": ["period", "twice"]}
    meta["error_metric"] = "err"
    (tmp_path / "sweep.json").write_text(json.dumps(meta))
    with kept_figures() as kept:
        draw_sweep(tmp_path)
    figs = _drawn(kept)
    (chart,) = figs["messages_vs_error.png"]
    assert (chart.ylabel, chart.legend) == ("broadcasts", ())  # one curve, no legend
    assert chart.lines[0][1] == 3  # through the three zipped points
    # One panel per value of the zipped axis, named by its first key.
    titles = [p.title for p in figs["iet_histograms.png"]]
    assert titles == ["period = 0.1", "period = 0.2", "period = 0.25"]
