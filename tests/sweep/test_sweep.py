"""Sweeps: grids, executors (process pool and a real Dask LocalCluster), resume, errors."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pyarrow.parquet as pq
import pytest

from etcsim import cli
from etcsim.errors import ScenarioError
from etcsim.sweep.grid import parse_values
from tests.conftest import SCENARIOS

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
    """Three thresholds x two seeds: the same summary.parquet values from both executors."""
    pool = _sweep(tmp_path / "pool", "--workers", "2")
    dask = _sweep(tmp_path / "dask", "--workers", "2", "--dask", "local")
    assert pool.num_rows == 6
    assert pool.equals(dask)
    assert len(set(pool.column("seed").to_pylist())) == 2
    assert len(set(pool.column("point").to_pylist())) == 6
    for name in ("messages_vs_error.png", "iet_histograms.png", "sweep.json"):
        assert (tmp_path / "pool" / name).is_file()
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
    deadline = time.time() + 120
    done = []
    while time.time() < deadline and len(done) < 2:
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
    ],
    ids=["bad-key", "bad-value", "bad-range", "no-equals"],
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
