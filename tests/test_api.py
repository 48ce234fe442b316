"""The Python API (`etcsim.load`, `etcsim.run`, `etcsim.sweep`), its import cost and cycles,
and the threshold-study example."""

import ast
import json
import subprocess
import sys
from pathlib import Path

import networkx as nx
import numpy as np
import pyarrow.compute as pc
import pytest

import etcsim
from etcsim.analysis.figures import kept_figures
from etcsim.analysis.metrics import broadcast_times
from etcsim.cli import main
from etcsim.runner import simulate
from tests.conftest import SCENARIOS, scenario
from tests.figure_contents import drawn

ROOT = Path(__file__).resolve().parent.parent


def test_run_a_shipped_scenario_in_memory(tmp_path, monkeypatch):
    """run('rendezvous') simulates the shipped file and writes nothing; the tables and summary
    are those of the runner."""
    monkeypatch.chdir(tmp_path)
    r = etcsim.run("rendezvous")
    assert not list(tmp_path.iterdir())
    direct = simulate(scenario("rendezvous"))
    assert r.summary == direct.summary and r.events.equals(direct.events)
    assert r.estimates.equals(direct.estimates) and r.estimates.num_rows > 0
    assert r.metrics == r.summary["metrics"]
    totals = r.summary["totals"]
    assert r.events.num_rows == totals["broadcasts"] + totals["deliveries"]
    assert r.records.num_rows == totals["broadcasts"]
    assert "Run('rendezvous'" in repr(r)


def test_overrides_and_seed_are_the_command_line_set(tmp_path):
    """overrides={'k': v} is --set k=v: the same bytes in the run folder."""
    api = tmp_path / "api"
    etcsim.run("rendezvous", overrides={"rendezvous.threshold.value": 0.2}, seed=3, out=api)
    cli = tmp_path / "cli"
    args = ["run", "rendezvous", "--out", str(cli), "--set", "rendezvous.threshold.value=0.2"]
    assert main([*args, "--seed", "3"]) == 0
    for name in (
        "events.parquet",
        "signals.parquet",
        "estimates.parquet",
        "records.parquet",
        "summary.json",
    ):
        assert (api / name).read_bytes() == (cli / name).read_bytes(), name
    summary = json.loads((api / "summary.json").read_text())
    assert summary["seed"] == 3
    assert (
        summary["totals"]["broadcasts"] > etcsim.run("rendezvous").summary["totals"]["broadcasts"]
    )


def test_write_and_figures_of_an_in_memory_run(tmp_path):
    """Run.write is the run folder; Run.figures draws the model's figures, Fig. 2.8 with the
    other laws run by the caller, not by the mechanism."""
    r = etcsim.run("consensus_six_agents", overrides={"horizon": 0.5})
    folder = r.write(tmp_path / "run")
    assert (folder / "summary.json").is_file() and (folder / "records.parquet").is_file()
    with kept_figures() as kept:
        paths = r.figures(tmp_path / "figs")
    figs = drawn(paths, kept, tmp_path / "figs")
    assert sorted(figs) == ["broadcasts.png", "errors.png", "states.png", "xi.png"]
    n, k = 6, 51  # six agents of four states, 0.5 s on the 0.01 s grid
    sent = broadcast_times(r.events, n)
    states = figs["states.png"]
    assert [panel.ylabel for panel in states] == ["x_1", "x_2", "x_3", "x_4"]
    assert states[0].legend == tuple(f"agent {i}" for i in range(1, n + 1))
    assert all([m for _, m in panel.lines] == [k] * n for panel in states)
    (raster,) = figs["broadcasts.png"]
    assert raster.title == f"Broadcasts ({sum(t.size for t in sent)} in all)"
    raster_lines = kept[tmp_path / "figs" / "broadcasts.png"].axes[0].lines
    for line, t in zip(raster_lines, sent, strict=True):
        np.testing.assert_array_equal(line.get_xdata(), t)
    # Fig. 2.7b: per agent, ||e_i|| on the grid plus a peak and a zero at each broadcast.
    errors = figs["errors.png"]
    assert [panel.ylabel for panel in errors] == [f"agent {i}" for i in range(1, n + 1)]
    for panel, t in zip(errors, sent, strict=True):
        assert panel.lines == (("||e_i||", k + 2 * t.size), ("h_i", k))
    (xi,) = figs["xi.png"]
    assert xi.yscale == "log" and xi.title == "Synchronisation error (Fig. 2.8)"
    assert xi.legend == ("etc_a (this run)", "continuous", "etc_b")
    assert xi.labelled == dict.fromkeys(xi.legend, k)
    assert [m for _, m in xi.lines[3:]] == [2, 2]  # r1 and r2 as horizontal lines


def test_errors_are_the_one_line_classes_with_file_and_key():
    with pytest.raises(etcsim.ScenarioError) as info:
        etcsim.load("rendezvous", overrides={"rendezvous.gain": -1.0})
    assert info.value.key == "rendezvous.gain" and info.value.file.endswith("rendezvous.yaml")
    assert str(info.value).startswith(f"error: {info.value.file}: rendezvous.gain:")
    with pytest.raises(etcsim.ScenarioError) as info:
        etcsim.load(SCENARIOS / "missing.yaml")
    assert info.value.file.endswith("missing.yaml")
    with pytest.raises(TypeError, match="plot=True needs out"):
        etcsim.run("rendezvous", plot=True)


@pytest.mark.parametrize(
    ("overrides", "key", "match"),
    [
        (["rendezvous.gain=2"], "", "expected a mapping {'key.path': value}, found list"),
        ({"rendezvous.gain": object()}, "rendezvous.gain", "found object <object"),
        ({"rendezvous.gain": {1, 2}}, "rendezvous.gain", "found set {1, 2}"),
    ],
    ids=["list_of_strings", "object", "set"],
)
def test_overrides_of_the_wrong_kind_are_scenario_errors(overrides, key, match):
    """Overrides that are not a mapping of YAML values raise `ScenarioError` (exit 2 in the
    CLI), naming the override, not AttributeError or TypeError."""
    with pytest.raises(etcsim.ScenarioError) as info:
        etcsim.load("rendezvous", overrides=overrides)
    assert info.value.file == "<overrides>" and info.value.key == key
    assert match in info.value.message


def test_a_loaded_scenario_runs_as_is():
    sc = etcsim.load("rendezvous", overrides={"horizon": 2.0})
    assert etcsim.run(sc).summary["t_end"] == 2.0
    with pytest.raises(TypeError, match="not to a Scenario"):
        etcsim.run(sc, seed=1)


def test_sweep_table_and_plot(tmp_path):
    """A grid in Python: one row per point, fewer messages for a higher floor; plot redraws."""
    s = etcsim.sweep(
        "cpf_delay_coordination",
        out=tmp_path / "sweep",
        overrides={"horizon": 60.0},
        grid={"cpf.threshold.c0": [0.002, 0.02]},
    )
    assert s.ran == 2 and s.skipped == 0 and s.table.num_rows == 2
    low = s.table.filter(pc.equal(s.table.column("cpf.threshold.c0"), 0.002))
    high = s.table.filter(pc.equal(s.table.column("cpf.threshold.c0"), 0.02))
    assert low.column("broadcasts")[0].as_py() > high.column("broadcasts")[0].as_py()
    paths = s.plot(y="deliveries")
    assert all(p.is_file() for p in paths)
    again = etcsim.sweep(
        "cpf_delay_coordination",
        out=tmp_path / "sweep",
        overrides={"horizon": 60.0},
        grid={"cpf.threshold.c0": [0.002, 0.02]},
    )
    assert again.ran == 0 and again.skipped == 2 and again.table.equals(s.table)
    with pytest.raises(etcsim.ScenarioError, match="grid.seed"):
        etcsim.sweep("rendezvous", out=tmp_path / "x", grid={"seed": [1, 2]})


def test_import_etcsim_loads_no_numerical_stack():
    """`import etcsim` stays light: the API, numpy and simpy load on first use."""
    heavy = "('numpy', 'simpy', 'etcsim.api')"
    code = f"import sys, etcsim; print(sorted(m for m in {heavy} if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_the_package_has_no_import_cycle():
    """Every import inside etcsim, at module level or in a function, forms an acyclic graph."""
    graph = nx.DiGraph()
    package = ROOT / "etcsim"
    for path in package.rglob("*.py"):
        module = ".".join(("etcsim", *path.relative_to(package).with_suffix("").parts))
        module = module.removesuffix(".__init__")
        graph.add_node(module)
        for node in ast.walk(ast.parse(path.read_text())):
            names = []
            if isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            elif isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            graph.add_edges_from((module, n) for n in names if n.startswith("etcsim"))
    assert list(nx.simple_cycles(graph)) == []


def test_threshold_study_example_runs(tmp_path):
    """tools/examples/threshold_study.py on a reduced grid: two floors, two delays."""
    script = ROOT / "tools" / "examples" / "threshold_study.py"
    args = ["--points", "2", "--horizon", "60", "--out", str(tmp_path / "study")]
    proc = subprocess.run([sys.executable, str(script), *args], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("delay")]
    assert len(lines) == 4
    assert (tmp_path / "study" / "messages_vs_error.png").is_file()
