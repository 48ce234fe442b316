"""The command line: run folder contract, atomic writes, one-line errors with exit status 2."""

import json
import subprocess
import sys

import pyarrow.parquet as pq
import pytest

from etcsim import cli, results
from tests.conftest import SCENARIOS


def _etcsim(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "etcsim", *args], capture_output=True, text=True, cwd=cwd
    )


def test_run_writes_the_run_folder(tmp_run):
    proc = _etcsim("run", str(SCENARIOS / "rendezvous.yaml"), "--out", str(tmp_run), "--plot")
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in tmp_run.iterdir()) == [
        "events.parquet",
        "figures",
        "scenario.resolved.yaml",
        "signals.parquet",
        "summary.json",
    ]
    summary = json.loads((tmp_run / "summary.json").read_text())
    assert {"scenario", "seed", "t_end", "totals", "agents", "metrics"} <= summary.keys()
    assert set(summary["agents"]["1"]) >= {
        "broadcasts",
        "deliveries",
        "drops",
        "iet_min",
        "iet_mean",
    }
    assert {"disagreement_final", "xi_norm_final"} <= summary["metrics"].keys()
    events = pq.read_table(tmp_run / "events.parquet")
    assert {"t", "kind", "agent", "peer", "seq", "t_sent"} <= set(events.column_names)
    assert set(events.column("kind").to_pylist()) == {"broadcast", "deliver"}
    assert events.num_rows == summary["totals"]["broadcasts"] + summary["totals"]["deliveries"]
    figures = sorted(p.name for p in (tmp_run / "figures").iterdir())
    assert figures == ["broadcasts.png", "disagreement.png", "trajectories.png"]
    # The resolved scenario runs again to the same bytes.
    again = tmp_run.parent / "again"
    assert (
        _etcsim("run", str(tmp_run / "scenario.resolved.yaml"), "--out", str(again)).returncode == 0
    )
    for name in ("events.parquet", "signals.parquet", "summary.json"):
        assert (tmp_run / name).read_bytes() == (again / name).read_bytes(), name


def test_random_channel_same_seed_same_bytes(tmp_path):
    args = [
        "--set",
        "channel.delay={model: exponential, mean: 0.02}",
        "--set",
        "channel.loss={model: bernoulli, p: 0.2}",
    ]
    for name, seed in (("a", "4"), ("b", "4"), ("c", "5")):
        main_args = ["run", str(SCENARIOS / "rendezvous.yaml"), "--out", str(tmp_path / name)]
        assert cli.main([*main_args, *args, "--seed", seed]) == 0
    a, b, c = ((tmp_path / n / "events.parquet").read_bytes() for n in "abc")
    assert a == b and a != c
    summary = json.loads((tmp_path / "a" / "summary.json").read_text())
    assert summary["totals"]["drops"] > 0 and summary["seed"] == 4


def test_validate_and_list(capsys):
    assert cli.main(["validate", str(SCENARIOS / "rendezvous_square.yaml")]) == 0
    assert "name: rendezvous_square" in capsys.readouterr().out
    assert cli.main(["list"]) == 0
    out = capsys.readouterr().out
    assert "rendezvous_square" in out and "rendezvous " in out


BASE = "name: bad\nmodel: rendezvous\nhorizon: 1.0\n"


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        (None, "bad.yaml: file not found"),
        ("name: [unclosed\n", "bad.yaml: invalid YAML: line 2, column 1:"),
        (
            BASE + "graph: {edges: [[1,2],[2,3],[3,4]]}\nhorizn: 3\n",
            "bad.yaml: horizn: unknown key",
        ),
        (
            BASE + "graph: {edges: [[1,2],[2,3],[3,4]]}\nseed: one\n",
            "bad.yaml: seed: expected an integer, found str 'one'",
        ),
        (
            BASE + "graph: {edges: [[1,2],[2,3],[3,4]]}\nchannel: {delay: {value: -0.1}}\n",
            "bad.yaml: channel.delay.value: expected a value >= 0.0, found -0.1",
        ),
        (
            BASE + "graph: {edges: [[1,2],[3,4]]}\n",
            "bad.yaml: graph: expected a strongly connected graph (assumption A2)",
        ),
    ],
    ids=["missing-file", "bad-yaml", "unknown-key", "wrong-type", "negative-delay", "disconnected"],
)
def test_bad_input_is_one_line_and_exit_2(tmp_path, text, expected):
    path = tmp_path / "bad.yaml"
    if text is not None:
        path.write_text(text)
    out = tmp_path / "out"
    proc = _etcsim("run", str(path), "--out", str(out))
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("error: ") and expected in lines[0], lines[0]
    assert not out.exists()


def test_interrupted_write_keeps_the_previous_folder(tmp_run, monkeypatch):
    """A failure mid-write leaves the old run folder whole and no partial folder behind."""
    args = ["run", str(SCENARIOS / "rendezvous.yaml"), "--out", str(tmp_run)]
    assert cli.main(args) == 0
    before = (tmp_run / "summary.json").read_bytes()

    def broken(*_):
        raise KeyboardInterrupt

    monkeypatch.setattr(results.pq, "write_table", broken)
    with pytest.raises(KeyboardInterrupt):
        cli.main([*args, "--set", "rendezvous.gain=2"])
    assert (tmp_run / "summary.json").read_bytes() == before
    assert [p.name for p in tmp_run.parent.iterdir()] == ["run"]


def test_zeno_is_one_line_exit_1(tmp_path):
    """A deliberate engine error (here: refusing to schedule) exits 1 with one line."""
    path = tmp_path / "z.yaml"
    path.write_text((SCENARIOS / "rendezvous.yaml").read_text())
    proc = _etcsim(
        "run",
        str(path),
        "--out",
        str(tmp_path / "o"),
        "--set",
        "solver.zeno_max_refires=1",
        "--set",
        "solver.zeno_window=10.0",
    )
    assert proc.returncode == 1
    assert proc.stderr.strip().startswith("error: zeno: agent ")
    assert len(proc.stderr.strip().splitlines()) == 1


def test_design_prints_gains_and_bounds(capsys):
    assert cli.main(["design", str(SCENARIOS / "consensus_six_agents.yaml")]) == 0
    out = capsys.readouterr().out
    assert "c      = 2251.4" in out and "a(L)   = 0.5" in out
    assert "r1     = 0.110205" in out and "r2     = 0.213921" in out
    assert "LMI    = -11.5775" in out
    assert "-0.04703" in out


def test_infeasible_design_is_one_line_exit_2(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text(
        (SCENARIOS / "consensus_six_agents.yaml").read_text().replace("tau: 1125.7", "tau: 1.0")
    )
    proc = _etcsim("design", str(path))
    assert proc.returncode == 2
    line = proc.stderr.strip()
    assert line.startswith(f"error: {path}: consensus.gains: LMI (2.31c) violated")
    assert "\n" not in line


def test_design_needs_a_model_with_gains():
    proc = _etcsim("design", str(SCENARIOS / "rendezvous.yaml"))
    assert proc.returncode == 2 and "expected a model with a gain design" in proc.stderr


def test_violated_solvability_condition_is_refused(tmp_path):
    """(3.24) fails for k_c = 0.02 (the author's code value): one line naming the key, exit 2."""
    proc = _etcsim(
        "validate", str(SCENARIOS / "cpf_delay.yaml"), "--set", "cpf.coordination.k_c=0.02"
    )
    assert proc.returncode == 2
    line = proc.stderr.strip()
    assert "\n" not in line
    assert line.startswith(
        f"error: {SCENARIOS / 'cpf_delay.yaml'}: cpf.coordination.k_c: "
        "expected condition (3.24) k_c <= c_u / g_max (vehicle 1) to hold"
    )


def test_violated_condition_only_warns_when_asked(caplog):
    from etcsim.scenario import load_scenario

    with caplog.at_level("WARNING"):
        load_scenario(
            SCENARIOS / "cpf_delay.yaml",
            ["cpf.coordination.k_c=0.02", "cpf.checks.on_violation=warn"],
        )
    assert "(3.24)" in caplog.text


def test_cpf_refuses_topology_events():
    proc = _etcsim(
        "validate",
        str(SCENARIOS / "cpf_delay_coordination.yaml"),
        "--set",
        "topology_events=[{t: 5.0, graph: {edges: [[1, 2], [2, 3], [3, 4], [4, 5], [5, 1]]}}]",
    )
    assert proc.returncode == 2
    assert "topology_events: expected none: Chapter 3 assumes a fixed graph" in proc.stderr
