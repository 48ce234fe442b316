"""Zeno guards beyond one instant: accumulating firings, and periodic grids too fine to run."""

import math
import subprocess
import sys

import numpy as np
import pytest

from etcsim.cli import main
from etcsim.engine.zeno import projected_firings

DECAY_TO_ZERO = "{kind: exp_decay, c0: 1.0e-300, c1: 0.5, c2: 200.0}"


def test_accumulating_firings_stop_the_run_in_one_line(tmp_path):
    """A threshold decaying to ~0 makes inter-event times shrink without end: the run stops with
    the one-line Zeno error (100 firings of one trigger within 1 ms), exit 1, no folder."""
    out = tmp_path / "run"
    args = [
        "run",
        "rendezvous",
        "--out",
        str(out),
        "--set",
        f"rendezvous.threshold={DECAY_TO_ZERO}",
    ]
    proc = subprocess.run([sys.executable, "-m", "etcsim", *args], capture_output=True, text=True)
    assert proc.returncode == 1
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: zeno: agent ")
    assert "100 times within" in lines[0] and "accumulating events" in lines[0]
    assert not out.exists()


def test_a_sampled_trigger_firing_at_every_check_is_not_zeno(tmp_path):
    """Sampled monitoring (M2) fires at most once per check: the same threshold runs to the end."""
    args = ["run", "rendezvous", "--out", str(tmp_path / "run"), "--set", "horizon=1.0"]
    args += ["--set", "monitoring.mode=sampled", "--set", f"rendezvous.threshold={DECAY_TO_ZERO}"]
    assert main(args) == 0


def test_a_grid_with_too_many_instants_is_refused_at_validation(capsys):
    """Periodic ticks or sampling finer than solver.max_ticks instants over the horizon: exit 2,
    one line naming the key."""
    cases = [
        (["monitoring.mode=sampled", "monitoring.Ts=1e-9"], "monitoring.Ts"),
        (["rendezvous.communication=periodic", "rendezvous.period=1e-20"], "rendezvous.period"),
    ]
    for overrides, key in cases:
        args = ["validate", "rendezvous"] + [a for o in overrides for a in ("--set", o)]
        assert main(args) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and f": {key}: expected at most solver.max_ticks = 1e+07" in err[0]
    assert main(["validate", "rendezvous", "--set", "monitoring.mode=sampled"]) == 0


def test_a_rate_growing_as_the_threshold_decays_stops_the_run_in_one_line(tmp_path):
    """A floor of 1e-300 under a decay of 1 1/s: firings never crowd 1 ms before t = 14 s, but
    the rate, projected with the threshold's decay, would need ~1e129 firings by the horizon:
    the run stops within the first seconds with the one-line Zeno error, exit 1, no folder."""
    out = tmp_path / "run"
    threshold = "cpf.threshold={kind: exp_decay, c0: 1.0e-300, c1: 0.1, c2: 1.0}"
    args = ["run", "cpf_delay_coordination", "--out", str(out), "--set", threshold]
    proc = subprocess.run([sys.executable, "-m", "etcsim", *args], capture_output=True, text=True)
    assert proc.returncode == 1
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: zeno: agent "), proc.stderr
    assert "more than solver.max_ticks" in lines[0]
    t_stop = float(lines[0].split("up to t=")[1].split(" s")[0])
    assert t_stop < 10.0
    assert not out.exists()


def test_projected_firings_match_the_closed_forms():
    """rate * integral of h(t)/h(s) ds: constant h gives rate (T - t); h = exp(-c s) gives
    rate (exp(c (T - t)) - 1) / c (trapezoid on 257 nodes, within 0.1 %); h reaching 0: inf."""
    assert projected_firings(3.0, 1.0, 5.0, None) == 12.0
    assert projected_firings(3.0, 1.0, 5.0, lambda s: np.full_like(s, 0.2)) == pytest.approx(12.0)
    c = 2.0
    exact = 3.0 * (math.exp(c * 4.0) - 1.0) / c
    found = projected_firings(3.0, 1.0, 5.0, lambda s: np.exp(-c * s))
    assert found == pytest.approx(exact, rel=1e-3)
    assert projected_firings(3.0, 1.0, 5.0, lambda s: 5.0 - s) == math.inf
    assert projected_firings(3.0, 5.0, 5.0, None) == 0.0
