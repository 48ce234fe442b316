"""Zeno guards beyond one instant: accumulating firings, and periodic grids too fine to run."""

import subprocess
import sys

from etcsim.cli import main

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
