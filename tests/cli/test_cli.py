"""The command line: run folder contract, atomic writes, one-line errors with exit status 2."""

import json
import subprocess
import sys

import numpy as np
import pyarrow.parquet as pq
import pytest
import yaml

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
        ".etcsim-run",
        "estimates.parquet",
        "events.parquet",
        "figures",
        "records.parquet",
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
    for name in ("events.parquet", "signals.parquet", "estimates.parquet", "summary.json"):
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
    """Ctrl-C mid-write: exit 130, the old run folder whole and no partial folder behind."""
    args = ["run", str(SCENARIOS / "rendezvous.yaml"), "--out", str(tmp_run)]
    assert cli.main(args) == 0
    before = (tmp_run / "summary.json").read_bytes()

    def broken(*_, **__):
        raise KeyboardInterrupt

    monkeypatch.setattr(results.pq, "write_table", broken)
    assert cli.main([*args, "--set", "rendezvous.gain=2"]) == 130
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


def test_info_json_reports_the_consensus_design(capsys):
    """`info --json` on a consensus scenario is the design report `etcsim design` prints."""
    path = str(SCENARIOS / "consensus_six_agents.yaml")
    assert cli.main(["info", path, "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert cli.main(["design", path]) == 0
    design = capsys.readouterr().out
    assert f"c      = {report['c']:.6g}   " in design and f"{report['c']:.6g}" == "2251.4"
    assert f"r1     = {report['r1']:.6g}   " in design and f"{report['r1']:.6g}" == "0.110205"
    assert report["a_L"] == pytest.approx(0.5, rel=1e-12)
    assert report["lmi_max_eig"] == pytest.approx(-11.5775, rel=1e-5)
    assert np.shape(report["K"]) == (1, 4) and np.shape(report["P"]) == (4, 4)


def test_info_json_reports_the_cpf_solvability_margins(capsys):
    """Each margin is the one `condition_margins` computes for the scenario, and holds."""
    from etcsim.cpf.coordination import condition_margins
    from etcsim.cpf.mechanism import desired_speed
    from etcsim.cpf.paths import build_paths
    from etcsim.scenario import load_scenario

    path = SCENARIOS / "cpf_delay.yaml"
    assert cli.main(["info", str(path), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    scenario = load_scenario(path)
    p = scenario.params
    # The mission's reach of gamma: from the start value 0 at most (v_max + k_c) T, plus 1.
    reach = (p.mpc.v_gamma_max + p.coordination.k_c) * scenario.horizon + 1.0
    margins = condition_margins(
        build_paths(p.paths),
        np.linspace(-reach, reach, 2001),
        speed=desired_speed(scenario),
        k_c=p.coordination.k_c,
        u_min=p.vehicles.u_min,
        u_max=p.vehicles.u_max,
        r_max=p.vehicles.r_max,
        v_max=p.mpc.v_gamma_max,
        k1=p.lyapunov.k1,
        k2=p.lyapunov.k2,
        k3=p.lyapunov.k3,
    )
    assert report.keys() == margins.keys()
    for name, margin in margins.items():
        assert report[name] == {"margin": pytest.approx(margin, rel=1e-12), "holds": True}
    # (3.24): c_u / g_max - k_c = (50 * 0.02 - 0.2) / 50 - 0.008 on the parallel lines.
    assert report["(3.24) k_c <= c_u / g_max (vehicle 1)"]["margin"] == pytest.approx(0.008)


def test_info_plain_output_is_an_aligned_listing(capsys):
    """One line per entry, values in one column; a violated condition reads `holds no`."""
    assert cli.main(["info", str(SCENARIOS / "consensus_six_agents.yaml")]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert "c               2251.4" in lines and "a_L             0.5" in lines
    assert "r1              0.110205" in lines
    overrides = ["--set", "cpf.coordination.k_c=0.02", "--set", "cpf.checks.on_violation=warn"]
    assert cli.main(["info", str(SCENARIOS / "cpf_delay_coordination.yaml"), *overrides]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len({line.index("margin") for line in lines}) == 1
    row = next(line for line in lines if line.startswith("(3.24) k_c <= c_u / g_max (vehicle 1)"))
    assert row.split()[-4:] == ["margin", "-0.004", "holds", "no"]
    assert next(line for line in lines if line.startswith("C1.1 ")).endswith("0.02  holds yes")


def test_info_lists_the_network_block_under_dotted_keys(capsys):
    """Spec 07 §11.2: the ``network`` block reads ``network.<key>``, a nested block one level
    deeper, each value in the one column."""
    assert cli.main(["info", str(SCENARIOS / "cpf_delay_tdma.yaml")]) == 0
    lines = capsys.readouterr().out.splitlines()
    rows = {line.split("  ")[0]: line.split("  ", 1)[1].strip() for line in lines}
    assert rows["network.delay_bound"] == "23.6"
    assert rows["network.lemma_3_2.bound"] == "1.757"
    assert rows["network.theorem_3_3"] == "holds yes  reasons none"
    assert rows["network.kinds.gamma"].split()[:4] == ["bits", "96", "frames", "1"]
    assert rows["network.agents.3"].startswith("kinds gamma  owned_slots [2]")
    assert len({line.index(rows[key]) for key, line in zip(rows, lines, strict=True)}) == 1


def test_info_needs_a_model_with_info():
    proc = _etcsim("info", str(SCENARIOS / "rendezvous.yaml"))
    assert proc.returncode == 2
    line = proc.stderr.strip()
    assert "\n" not in line
    assert line == (
        f"error: {SCENARIOS / 'rendezvous.yaml'}: model: "
        "expected a model with an info report, found 'rendezvous'"
    )


@pytest.mark.parametrize("command", ["validate", "run"])
@pytest.mark.parametrize(
    ("override", "key"),
    [
        ("channel.delay={model: distance, speed: 1500.0}", "channel.delay"),
        ("channel.links=[{src: 1, dst: 2, delay: {model: distance}}]", "channel.links.0.delay"),
    ],
    ids=["channel", "link"],
)
def test_distance_delay_without_positions_is_refused(tmp_path, command, override, key):
    """The coordination model's agents have no positions: one line naming the key, exit 2."""
    path = SCENARIOS / "cpf_delay_coordination.yaml"
    out = tmp_path / "out"
    extra = ["--out", str(out)] if command == "run" else []
    proc = _etcsim(command, str(path), "--set", override, *extra)
    assert proc.returncode == 2
    line = proc.stderr.strip()
    assert "\n" not in line
    assert line.startswith(f"error: {path}: {key}: expected a delay model without positions")
    assert not out.exists()


def test_vehicles_accept_a_distance_delay(capsys):
    """cpf vehicles report positions, so a distance delay validates."""
    override = "channel.delay={model: distance, speed: 1500.0}"
    assert cli.main(["validate", str(SCENARIOS / "cpf_delay.yaml"), "--set", override]) == 0
    assert "model: distance" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("name", "overrides", "Ts"),
    [
        ("cpf_delay", ["monitoring.mode=sampled"], 0.2),
        ("cpf_delay_coordination", ["monitoring.mode=sampled", "cpf.tick=0.5"], 0.5),
        ("cpf_delay", ["monitoring.mode=sampled", "monitoring.Ts=0.05"], 0.05),
        ("cpf_delay", [], 0.001),
        ("consensus_six_agents", ["monitoring.mode=sampled"], 0.001),
    ],
    ids=["cpf-tick", "coordination-tick", "cpf-explicit", "cpf-exact", "consensus"],
)
def test_resolved_scenario_shows_the_sampling_period(capsys, name, overrides, Ts):
    """Sampled CPF monitoring defaults to Ts = cpf.tick; an explicit Ts and other models keep
    theirs."""
    args = [item for o in overrides for item in ("--set", o)]
    assert cli.main(["validate", str(SCENARIOS / f"{name}.yaml"), *args]) == 0
    assert yaml.safe_load(capsys.readouterr().out)["monitoring"]["Ts"] == Ts


def test_an_explicit_sampling_period_in_the_file_wins(tmp_path, capsys):
    path = tmp_path / "sampled.yaml"
    path.write_text(
        f"extends: {SCENARIOS / 'cpf_delay.yaml'}\nmonitoring: {{mode: sampled, Ts: 0.05}}\n"
    )
    assert cli.main(["validate", str(path)]) == 0
    resolved = capsys.readouterr().out
    assert yaml.safe_load(resolved)["monitoring"]["Ts"] == 0.05
    # The resolved scenario carries the period it used, so it loads back to the same one.
    again = tmp_path / "resolved.yaml"
    again.write_text(resolved)
    assert cli.main(["validate", str(again), "--set", "cpf.tick=0.4"]) == 0
    assert yaml.safe_load(capsys.readouterr().out)["monitoring"]["Ts"] == 0.05


def test_warnings_of_a_failing_command_are_not_printed(capsys, monkeypatch):
    """A command that stops with an etcsim error prints its one line only (numpy's overflow
    warnings before a solver failure are its symptoms); a command that finishes prints each
    distinct warning once, after its output."""
    import warnings

    import etcsim.cli as cli
    from etcsim.errors import SolverError

    def failing(args):
        for _ in range(3):
            warnings.warn("overflow encountered in multiply", RuntimeWarning, stacklevel=1)
        raise SolverError(1.5, "RK45", "non-finite right-hand side")

    def finishing(args):
        for _ in range(3):
            warnings.warn("overflow encountered in multiply", RuntimeWarning, stacklevel=1)
        print("done")
        return 0

    monkeypatch.setattr(cli, "_cmd_validate", failing)
    assert cli.main(["validate", "rendezvous"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        "error: solver RK45 failed at t=1.5 s: non-finite right-hand side; check the model's "
        "right-hand side there, or solver.method"
    ]
    monkeypatch.setattr(cli, "_cmd_validate", finishing)
    assert cli.main(["validate", "rendezvous"]) == 0
    captured = capsys.readouterr()
    assert captured.out == "done\n"
    assert captured.err.count("RuntimeWarning: overflow encountered in multiply") == 1


def test_info_lists_records_one_numbered_row_each(capsys):
    """A list of per-target records (slap) reads ``targets.1 ...``, not a Python repr."""
    assert cli.main(["info", str(SCENARIOS / "slap_sim1_a.yaml")]) == 0
    out = capsys.readouterr().out
    rows = {line.split("  ")[0]: line for line in out.splitlines()}
    assert "targets.1" in rows and "bound_log_det" in rows["targets.1"]
    assert "{" not in out and "'" not in out


def test_help_speaks_plain_text(capsys):
    """``--help``: no reStructuredText backticks, and info says what it reports."""
    assert cli.main(["--help"]) == 0
    out = capsys.readouterr().out
    assert "``" not in out
    assert "network and its delay bounds" in " ".join(out.split())
