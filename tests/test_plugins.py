"""Plug-in mechanisms (entry-point group ``etcsim.mechanisms``): the example, installed for real.

The example of ``tools/examples/custom_mechanism`` is installed with pip into a folder of its
own, beside a hand-written broken distribution; every command runs in a subprocess with that
folder on ``PYTHONPATH``, so this process never sees either.
"""

import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
import scipy.integrate
import scipy.linalg
import yaml

from etcsim.engine import Topology
from etcsim.models import BUILTIN_MODELS

EXAMPLE = Path(__file__).resolve().parent.parent / "tools" / "examples" / "custom_mechanism"
SCENARIO = EXAMPLE / "scenarios" / "double_integrator.yaml"
BROKEN = {
    "missing_module = etcsim_no_such_module:MECHANISM": (
        "ModuleNotFoundError: No module named 'etcsim_no_such_module'"
    ),
    "no_contract = json:JSONDecoder": (
        "expected a mechanism, found an object without Params, check, behaviours, metrics, "
        "figures, error_metric, has_positions"
    ),
    "rendezvous = json:JSONDecoder": (
        "expected a new model name, found 'rendezvous', a model name in use"
    ),
    "graph = json:JSONDecoder": "expected a new model name, found 'graph', a scenario key",
}


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    """A folder holding the installed example and a broken distribution of four entry points."""
    root = tmp_path_factory.mktemp("plugins")
    source = root / "source"
    # A copy: building writes build/ and *.egg-info beside the sources.
    ignore = shutil.ignore_patterns("build", "*.egg-info", "__pycache__", ".pytest_cache")
    shutil.copytree(EXAMPLE, source, ignore=ignore)
    target = root / "site"
    # With build isolation: setuptools < 70.1 (a fresh venv's 65) cannot build a wheel without
    # the `wheel` package, so pip takes a recent setuptools from the configured index.
    done = subprocess.run(
        [sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", target, source],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    broken = target / "etcsim_broken_plugin-0.0.1.dist-info"
    broken.mkdir()
    (broken / "METADATA").write_text(
        "Metadata-Version: 2.1\nName: etcsim-broken-plugin\nVersion: 0.0.1\n"
    )
    (broken / "entry_points.txt").write_text("[etcsim.mechanisms]\n" + "\n".join(BROKEN) + "\n")
    return target


def _python(site: Path, *args: str, cwd: Path) -> subprocess.CompletedProcess:
    path = os.pathsep.join(filter(None, [str(site), os.environ.get("PYTHONPATH")]))
    return subprocess.run(
        [sys.executable, *args],
        env={**os.environ, "PYTHONPATH": path},
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=300,
    )


def _etcsim(site: Path, *args: str, cwd: Path) -> subprocess.CompletedProcess:
    return _python(site, "-m", "etcsim", *args, cwd=cwd)


def test_list_models_names_each_origin_and_each_broken_plugin(site, tmp_path):
    """Built-in models first, then the plug-in with its distribution; one line per broken one."""
    done = _etcsim(site, "list", "--models", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    rows = [line.split() for line in done.stdout.splitlines()]
    assert rows[: len(BUILTIN_MODELS)] == [[name, "built-in"] for name in BUILTIN_MODELS]
    assert ["double_integrator", "etcsim-double-integrator", "0.1.0"] in rows
    lines = done.stdout.splitlines()
    assert len(lines) == len(BUILTIN_MODELS) + 1 + len(BROKEN)
    for entry_point, reason in BROKEN.items():
        (line,) = [line for line in lines if f"'{entry_point}'" in line]
        assert line.endswith(f"(etcsim-broken-plugin 0.0.1): {reason}")
        assert line.split()[:3] == [entry_point.split()[0], "etcsim-broken-plugin", "0.0.1"]
    plain = _etcsim(site, "list", cwd=tmp_path)
    assert "rendezvous_square" in plain.stdout and "built-in" not in plain.stdout


def _disagreement_bound(resolved: dict) -> float:
    """||xi(T)|| <= ||exp(F T) xi(0)|| + sqrt(N) eps int_0^T ||exp(F s) G|| ds, with sigma = 0.

    The network is x' = F x - G e with F = I (x) A - L (x) B K, G = L (x) B K and e = xhat - x
    (no delay: the estimates of j are j's replica). xi = (Pi (x) I) x, Pi = I - 1 r^T, commutes
    with F (L 1 = 0, r^T L = 0) and Pi G = G, so xi' = F xi - G e and variation of constants
    gives the bound, with ||e|| <= sqrt(N) eps: each ||e_i|| <= eps, the trigger's invariant when
    sigma = 0 (no violation). The integral is a trapezoid sum at 0.01 s, given a 1 % margin.
    """
    p = resolved["double_integrator"]
    topology = Topology.from_edges(resolved["graph"]["edges"], directed=False)
    x0 = np.hstack([p["initial_positions"], p["initial_velocities"]])
    n_agents, n = x0.shape
    d = n // 2
    a = np.kron([[0.0, 1.0], [0.0, 0.0]], np.eye(d))
    bk = np.kron([[0.0, 0.0], [p["kp"], p["kv"]]], np.eye(d))
    laplacian = topology.laplacian()
    f = np.kron(np.eye(n_agents), a) - np.kron(laplacian, bk)
    g = np.kron(laplacian, bk)
    pi = np.eye(n_agents) - np.outer(np.ones(n_agents), topology.left_eigenvector())
    xi0 = np.kron(pi, np.eye(n)) @ x0.reshape(-1)
    horizon, h = resolved["horizon"], 0.01
    step, m, norms = scipy.linalg.expm(f * h), g, []
    for _ in range(round(horizon / h) + 1):
        norms.append(np.linalg.norm(m, 2))
        m = step @ m
    gain = 1.01 * scipy.integrate.trapezoid(norms, dx=h)
    transient = np.linalg.norm(scipy.linalg.expm(f * horizon) @ xi0)
    return float(transient + gain * math.sqrt(n_agents) * p["threshold"]["eps"])


def test_run_reaches_consensus_within_the_bound(site, tmp_path):
    """`etcsim run` on the example's scenario: broadcasts, figures and ||xi(T)|| under the bound.

    With sigma = 0 and eps = 0.05 the bound of `_disagreement_bound` is 0.31, against
    ||xi(0)|| = 11.5.
    """
    out = tmp_path / "run"
    overrides = ["double_integrator.threshold.sigma=0", "double_integrator.threshold.eps=0.05"]
    args = [a for o in overrides for a in ("--set", o)]
    done = _etcsim(site, "run", str(SCENARIO), "--out", str(out), "--plot", *args, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["model"] == "double_integrator"
    assert summary["totals"]["broadcasts"] > 0 and summary["totals"]["violations"] == 0
    resolved = yaml.safe_load((out / "scenario.resolved.yaml").read_text())
    bound = _disagreement_bound(resolved)
    assert bound < 0.35
    assert 0 < summary["metrics"]["xi_norm_final"] < bound
    assert {p.name for p in (out / "figures").iterdir()} == {
        "states.png",
        "broadcasts.png",
        "xi.png",
    }


def test_a_scenario_on_a_broken_plugin_is_one_line_on_model(site, tmp_path):
    """Exit status 2 and one line on `model` that says why the plug-in is left out."""
    path = tmp_path / "broken.yaml"
    path.write_text(SCENARIO.read_text().replace("model: double_integrator", "model: no_contract"))
    done = _etcsim(site, "validate", str(path), cwd=tmp_path)
    assert done.returncode == 2
    assert done.stderr.splitlines() == [
        f"error: {path}: model: expected one of {', '.join(BUILTIN_MODELS)}, "
        "double_integrator, found 'no_contract' (plug-in 'no_contract = json:JSONDecoder' "
        f"(etcsim-broken-plugin 0.0.1): {BROKEN['no_contract = json:JSONDecoder']})"
    ]


def test_sweep_workers_find_the_plugin(site, tmp_path):
    """A process pool and a Dask LocalCluster, fresh processes both, give the same table."""
    grid = ["--grid", "double_integrator.threshold.sigma=0.05,0.2", "--workers", "2"]
    tables = []
    for name, extra in (("pool", []), ("dask", ["--dask", "local"])):
        out = tmp_path / name
        done = _etcsim(site, "sweep", str(SCENARIO), "--out", str(out), *grid, *extra, cwd=tmp_path)
        assert done.returncode == 0, done.stderr
        tables.append(pq.read_table(out / "summary.parquet"))
    pool, dask = tables
    assert pool.column("double_integrator.threshold.sigma").to_pylist() == [0.05, 0.2]
    assert min(pool.column("broadcasts").to_pylist()) > 0
    assert pool.equals(dask)


def test_discovery_is_lazy(site, tmp_path):
    """`import etcsim` and `etcsim.models` import no plug-in; the first look-up does."""
    script = (
        "import sys, etcsim, etcsim.models\n"
        "assert 'etcsim_double_integrator' not in sys.modules\n"
        "assert 'double_integrator' in etcsim.models.MODELS\n"
        "assert 'etcsim_double_integrator' in sys.modules\n"
    )
    done = _python(site, "-c", script, cwd=tmp_path)
    assert done.returncode == 0, done.stderr


def test_the_example_passes_its_own_tests(site, tmp_path):
    """The example's test file, against the installed copy (-P: not the sources beside it)."""
    source = site.parent / "source"
    done = _python(
        site, "-P", "-m", "pytest", "-q", "-p", "no:cacheprovider", str(source), cwd=tmp_path
    )
    assert done.returncode == 0, done.stdout + done.stderr
