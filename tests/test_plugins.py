"""Plug-ins (entry-point groups ``etcsim.mechanisms``, ``etcsim.delays``, ``etcsim.losses``).

The examples of ``tools/examples/custom_mechanism`` and ``tools/examples/custom_channel`` are
installed with pip into a folder of their own, beside a hand-written broken distribution; every
command runs in a subprocess with that folder on ``PYTHONPATH``, so this process never sees
any of them.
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
from etcsim.engine.channel import BUILTIN_DELAYS, BUILTIN_LOSSES
from etcsim.mechanisms import BUILTIN_MECHANISMS

ROOT = Path(__file__).resolve().parent.parent
EXAMPLE = ROOT / "tools" / "examples" / "custom_mechanism"
CHANNEL_EXAMPLE = ROOT / "tools" / "examples" / "custom_channel"
SCENARIO = EXAMPLE / "scenarios" / "double_integrator.yaml"
RENDEZVOUS = ROOT / "scenarios" / "rendezvous.yaml"
BROKEN = {
    "missing_module = etcsim_no_such_module:MECHANISM": (
        "ModuleNotFoundError: No module named 'etcsim_no_such_module'"
    ),
    "no_contract = json:JSONDecoder": (
        "expected a mechanism, found an object without Params, error_metric, check, "
        "has_positions, behaviours, metrics, figures"
    ),
    "rendezvous = json:JSONDecoder": (
        "expected a new model name, found 'rendezvous', a model name in use"
    ),
    "graph = json:JSONDecoder": "expected a new model name, found 'graph', a scenario key",
}
MISLABELLED = "mislabelled = etcsim_channel_example:ParetoDelay"
# Broken channel models by entry-point group: entry point -> why it is left out.
BROKEN_CHANNEL = {
    "etcsim.delays": {
        "missing_module = etcsim_no_such_module:Delay": (
            "ModuleNotFoundError: No module named 'etcsim_no_such_module'"
        ),
        "decoder = json:JSONDecoder": (
            "expected a configuration class (a dataclass), found JSONDecoder"
        ),
        "constant = etcsim_channel_example:ParetoDelay": (
            "expected a new delay model name, found 'constant', one in use"
        ),
        MISLABELLED: "expected a field model: Literal['mislabelled'], found Literal['pareto']",
        "every_nth = etcsim_channel_example:EveryNthLoss": (
            "expected a delay model, found a class without sample"
        ),
    },
    "etcsim.losses": {
        "pareto = etcsim_channel_example:ParetoDelay": (
            "expected a loss model, found a class without lost"
        ),
    },
}


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    """A folder holding both installed examples and a broken distribution of the entry points
    of `BROKEN` and `BROKEN_CHANNEL`."""
    root = tmp_path_factory.mktemp("plugins")
    source, channel_source = root / "source", root / "channel_source"
    # Copies: building writes build/ and *.egg-info beside the sources.
    ignore = shutil.ignore_patterns("build", "*.egg-info", "__pycache__", ".pytest_cache")
    shutil.copytree(EXAMPLE, source, ignore=ignore)
    shutil.copytree(CHANNEL_EXAMPLE, channel_source, ignore=ignore)
    target = root / "site"
    # With build isolation: setuptools < 70.1 (a fresh venv's 65) cannot build a wheel without
    # the `wheel` package, so pip takes a recent setuptools from the configured index.
    pip = [sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", target]
    done = subprocess.run(
        [*pip, source, channel_source], capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr
    broken = target / "etcsim_broken_plugin-0.0.1.dist-info"
    broken.mkdir()
    (broken / "METADATA").write_text(
        "Metadata-Version: 2.1\nName: etcsim-broken-plugin\nVersion: 0.0.1\n"
    )
    groups = {"etcsim.mechanisms": BROKEN, **BROKEN_CHANNEL}
    text = "".join(f"[{g}]\n" + "".join(f"{e}\n" for e in lines) for g, lines in groups.items())
    (broken / "entry_points.txt").write_text(text)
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
    """Per scenario key, built-in models first, then each plug-in with its distribution, one
    line per broken one saying why."""
    done = _etcsim(site, "list", "--models", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    rows = [line.split() for line in lines]
    keys = [row[0] for row in rows]
    families = [
        ("model", list(BUILTIN_MECHANISMS), BROKEN),
        ("channel.delay", list(BUILTIN_DELAYS), BROKEN_CHANNEL["etcsim.delays"]),
        ("channel.loss", list(BUILTIN_LOSSES), BROKEN_CHANNEL["etcsim.losses"]),
    ]
    assert keys == [key for key, builtins, broken in families for _ in [*builtins, 1, *broken]]
    for key, builtins, _ in families:
        start = keys.index(key)
        assert rows[start : start + len(builtins)] == [[key, n, "built-in"] for n in builtins]
    assert ["model", "double_integrator", "etcsim-double-integrator", "0.1.0"] in rows
    assert ["channel.delay", "pareto", "etcsim-channel-example", "0.1.0"] in rows
    assert ["channel.loss", "every_nth", "etcsim-channel-example", "0.1.0"] in rows
    for key, _, broken in families:
        for entry_point, reason in broken.items():
            (line,) = [line for line in lines if f"'{entry_point}'" in line]
            assert line.endswith(f"(etcsim-broken-plugin 0.0.1): {reason}")
            name = entry_point.split()[0]
            assert line.split()[:4] == [key, name, "etcsim-broken-plugin", "0.0.1"]
    plain = _etcsim(site, "list", cwd=tmp_path)
    assert "rendezvous_square" in plain.stdout and "built-in" not in plain.stdout


def test_a_run_draws_from_the_plugin_channel_models(site, tmp_path):
    """Rendezvous over a Pareto delay and every third transmission lost, per link: each delay
    at least `scale`, and on each link exactly the 3rd, 6th, ... message dropped."""
    out = tmp_path / "run"
    overrides = [
        "channel.delay={model: pareto, scale: 0.02, alpha: 3.0}",
        "channel.loss={model: every_nth, n: 3}",
    ]
    args = [a for o in overrides for a in ("--set", o)]
    done = _etcsim(site, "run", str(RENDEZVOUS), "--out", str(out), *args, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    resolved = yaml.safe_load((out / "scenario.resolved.yaml").read_text())
    assert resolved["channel"]["delay"] == {"model": "pareto", "scale": 0.02, "alpha": 3.0}
    assert resolved["channel"]["loss"] == {"model": "every_nth", "n": 3}
    events = pq.read_table(out / "events.parquet").to_pylist()
    deliveries = [e for e in events if e["kind"] == "deliver"]
    drops = [e for e in events if e["kind"] == "drop"]
    assert len(deliveries) > 20 and drops and {e["reason"] for e in drops} == {"every_nth"}
    assert min(e["t"] - e["t_sent"] for e in deliveries) >= 0.02 - 1e-12
    # Every broadcast goes to every neighbour, so a sender's k-th message (seq k) is the k-th
    # on each of its links.
    seqs = {}
    for e in events:
        if e["kind"] == "broadcast":
            seqs.setdefault(e["agent"], []).append(e["seq"])
    links = {(e["peer"], e["agent"]) for e in deliveries}
    assert len(links) == 6
    for src, dst in links:
        lost = sorted(e["seq"] for e in drops if (e["peer"], e["agent"]) == (src, dst))
        assert lost == [k for k in seqs[src] if k % 3 == 0], (src, dst)


@pytest.mark.parametrize(
    ("override", "message"),
    [
        (
            "channel.delay={model: pareto, scale: 0.02, alpha: 0}",
            "channel.delay.alpha: expected a value > 0.0, found 0.0",
        ),
        (
            "channel.links=[{src: 1, dst: 2, loss: {model: every_nth, n: 2, m: 1}}]",
            "channel.links.0.loss.m: unknown key; expected one of: model, n",
        ),
        (
            "channel.delay={model: mislabelled}",
            f"channel.delay.model: expected one of {', '.join(BUILTIN_DELAYS)}, pareto, found "
            f"'mislabelled' (plug-in '{MISLABELLED}' (etcsim-broken-plugin 0.0.1): "
            f"{BROKEN_CHANNEL['etcsim.delays'][MISLABELLED]})",
        ),
    ],
    ids=["bound", "unknown-key", "broken"],
)
def test_plugin_channel_models_are_validated_in_one_line(site, tmp_path, override, message):
    """The plug-in's fields go through the schema: exit status 2 and one line naming the key."""
    done = _etcsim(site, "validate", str(RENDEZVOUS), "--set", override, cwd=tmp_path)
    assert done.returncode == 2
    assert done.stderr.splitlines() == [f"error: {RENDEZVOUS}: {message}"]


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
        f"error: {path}: model: expected one of {', '.join(BUILTIN_MECHANISMS)}, "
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
    """`import etcsim` and `etcsim.mechanisms` import no plug-in, nor does a scenario on built-in
    channel models; the first look-up of a plug-in's name does."""
    script = (
        "import sys, etcsim, etcsim.mechanisms\n"
        "from etcsim.engine.channel import DELAY_MODELS\n"
        "from etcsim.scenario import load_scenario\n"
        "assert 'etcsim_double_integrator' not in sys.modules\n"
        "assert 'double_integrator' in etcsim.mechanisms.MECHANISMS\n"
        "assert 'etcsim_double_integrator' in sys.modules\n"
        f"load_scenario({str(RENDEZVOUS)!r})\n"
        "assert 'etcsim_channel_example' not in sys.modules\n"
        "assert 'pareto' in DELAY_MODELS\n"
        "assert 'etcsim_channel_example' in sys.modules\n"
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
