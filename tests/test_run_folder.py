"""The run folder after a killed writer: hidden leftovers cleaned, a missing folder restored."""

import os
import subprocess

from etcsim.cli import main
from etcsim.results import recover


def _gone_pid() -> int:
    child = subprocess.Popen(["true"])
    child.wait()
    return child.pid


def test_a_directory_is_not_a_scenario(tmp_path, capsys):
    assert main(["run", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"error: {tmp_path}: expected a scenario file, found a directory"


def test_leftover_partial_of_a_dead_writer_is_removed_by_the_next_run(tmp_path):
    """An empty `.run.partial-PID` of a killed run disappears with the next run of `run`."""
    out = tmp_path / "run"
    leftover = tmp_path / f".run.partial-{_gone_pid()}"
    leftover.mkdir()
    assert main(["run", "rendezvous", "--out", str(out), "--set", "horizon=0.5"]) == 0
    assert not leftover.exists() and (out / "summary.json").is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


def test_a_kill_between_the_two_renames_is_repaired(tmp_path):
    """`out` moved aside, the new folder not yet in place: the complete new one is promoted;
    failing that, the old one is put back."""
    out = tmp_path / "run"
    assert main(["run", "rendezvous", "--out", str(out), "--set", "horizon=0.5"]) == 0
    pid = _gone_pid()
    old = tmp_path / f".run.old-{pid}"
    os.replace(out, old)
    partial = tmp_path / f".run.partial-{pid}"
    partial.mkdir()
    (partial / "events.parquet").write_bytes(b"")  # killed while writing: no summary.json
    recover(out)
    assert (out / "summary.json").is_file() and not old.exists() and not partial.exists()
    os.replace(out, old)
    complete = tmp_path / f".run.partial-{pid}"
    os.replace(old, complete)
    recover(out)
    assert (out / "summary.json").is_file() and sorted(p.name for p in tmp_path.iterdir()) == [
        "run"
    ]


def test_a_live_writers_folders_are_left_alone(tmp_path):
    """Another process still writing the same output keeps its hidden folder."""
    out = tmp_path / "run"
    mine = tmp_path / f".run.partial-{os.getpid()}"
    mine.mkdir()
    recover(out)
    assert mine.exists()
