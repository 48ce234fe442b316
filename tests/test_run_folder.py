"""The run folder: only a run folder is ever replaced, and after a killed writer hidden
leftovers are cleaned and a missing folder restored."""

import json
import os
import shutil
import subprocess

import pytest

import etcsim
from etcsim import api
from etcsim.cli import main
from etcsim.errors import ScenarioError
from etcsim.results import MARKER, recover
from tests.conftest import SCENARIOS

QUICK = ["--set", "horizon=0.5"]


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


def _snapshot(root):
    """Every path under `root` with its bytes (None for a folder): what must stay untouched."""
    return {
        str(p.relative_to(root)): None if p.is_dir() else p.read_bytes()
        for p in sorted(root.rglob("*"))
    }


# Each setup below makes the user's files in tmp_path and returns (cwd, scenario, --out, what
# the one-line error says it found there).


def _user_folder(tmp_path):
    (tmp_path / "d").mkdir()
    (tmp_path / "d" / "notes.txt").write_text("x\n")
    return tmp_path, "rendezvous", "d", "found a folder holding notes.txt"


def _scenario_folder(tmp_path):
    shutil.copy(SCENARIOS / "rendezvous.yaml", tmp_path / "rendezvous.yaml")
    (tmp_path / "plot.py").write_text("print(1)\n")
    (tmp_path / "data.csv").write_text("t,x\n")
    (tmp_path / "more").mkdir()
    scenario, found = tmp_path / "rendezvous.yaml", "data.csv, more, plot.py and 1 more"
    return tmp_path.parent, str(scenario), str(tmp_path), f"found a folder holding {found}"


def _a_file(tmp_path):
    (tmp_path / "f").write_text("mine\n")
    return tmp_path, "rendezvous", "f", "expected a run folder, found a file"


def _current_directory(tmp_path):
    shutil.copy(SCENARIOS / "rendezvous.yaml", tmp_path / "rendezvous.yaml")
    return tmp_path, "rendezvous.yaml", ".", "found the current directory"


def _above_the_current_directory(tmp_path):
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "notes.txt").write_text("x\n")
    return tmp_path / "sub", "rendezvous", "..", "found a folder above the current directory"


def _a_run_folder_with_notes(tmp_path):
    assert main(["run", "rendezvous", "--out", str(tmp_path / "run"), *QUICK]) == 0
    (tmp_path / "run" / "notes.txt").write_text("x\n")
    return tmp_path, "rendezvous", "run", "found a folder holding notes.txt"


def _under_a_file(tmp_path):
    (tmp_path / "f").write_text("mine\n")
    return (
        tmp_path,
        "rendezvous",
        "f/sub/run",
        "expected a writable place, found a file in the way: f",
    )


@pytest.mark.parametrize(
    "setup",
    [
        _user_folder,
        _scenario_folder,
        _a_file,
        _current_directory,
        _above_the_current_directory,
        _a_run_folder_with_notes,
        _under_a_file,
    ],
    ids=["user-folder", "scenario-folder", "file", "cwd", "cwd-parent", "run-notes", "unwritable"],
)
def test_out_refuses_what_is_not_a_run_folder_and_touches_nothing(
    setup, tmp_path, monkeypatch, capsys
):
    """`--out` at a path etcsim did not write: one line, exit 2, every byte of the user's kept."""
    monkeypatch.chdir(tmp_path)
    cwd, scenario, out, found = setup(tmp_path)
    monkeypatch.chdir(cwd)
    before = _snapshot(tmp_path)
    capsys.readouterr()
    assert main(["run", scenario, "--out", out, *QUICK]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"error: {out}: expected ")
    assert found in err
    assert _snapshot(tmp_path) == before


def test_api_out_refuses_before_simulating(tmp_path, monkeypatch):
    """etcsim.run(out=...) raises ScenarioError naming the folder, and never starts the run."""
    folder = tmp_path / "d"
    folder.mkdir()
    (folder / "notes.txt").write_text("x\n")

    def never(*_, **__):
        raise AssertionError("simulated before refusing out=")

    monkeypatch.setattr(api, "simulate", never)
    with pytest.raises(ScenarioError, match=r"d: expected .* found a folder holding notes\.txt"):
        etcsim.run("rendezvous", overrides={"horizon": 0.5}, out=folder)
    assert [p.name for p in folder.iterdir()] == ["notes.txt"]


def test_run_write_refuses_a_file(tmp_path):
    """Run.write into a file raises ScenarioError and leaves the file as it was."""
    r = etcsim.run("rendezvous", overrides={"horizon": 0.5})
    (tmp_path / "f").write_text("mine\n")
    with pytest.raises(ScenarioError, match="expected a run folder, found a file"):
        r.write(tmp_path / "f")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f"]
    assert (tmp_path / "f").read_text() == "mine\n"


def test_rerunning_replaces_the_run_folder(tmp_run):
    """A run folder (it carries the marker) is replaced by the next run into it."""
    assert main(["run", "rendezvous", "--out", str(tmp_run), *QUICK]) == 0
    marker = json.loads((tmp_run / MARKER).read_text())
    assert marker == {"etcsim": etcsim.__version__, "format": 1}
    before = json.loads((tmp_run / "summary.json").read_text())
    assert main(["run", "rendezvous", "--out", str(tmp_run), "--set", "horizon=1"]) == 0
    after = json.loads((tmp_run / "summary.json").read_text())
    assert (before["t_end"], after["t_end"]) == (0.5, 1.0)
    assert [p.name for p in tmp_run.parent.iterdir()] == ["run"]


def test_a_run_folder_from_before_the_marker_is_replaced(tmp_run):
    """A folder of run-folder names alone, with summary.json but no marker, is etcsim's."""
    assert main(["run", "rendezvous", "--out", str(tmp_run), "--plot", *QUICK]) == 0
    (tmp_run / MARKER).unlink()
    assert main(["run", "rendezvous", "--out", str(tmp_run), *QUICK]) == 0
    assert (tmp_run / MARKER).is_file() and not (tmp_run / "figures").exists()


def test_an_empty_folder_is_written(tmp_path):
    """An empty existing folder holds nothing to lose: the run folder takes its place."""
    (tmp_path / "e").mkdir()
    assert main(["run", "rendezvous", "--out", str(tmp_path / "e"), *QUICK]) == 0
    assert (tmp_path / "e" / "summary.json").is_file()


def test_recover_leaves_a_hidden_folder_that_is_not_ours(tmp_path):
    """A dead writer's name on a folder holding a user's file: neither removed nor promoted."""
    out = tmp_path / "run"
    stranger = tmp_path / f".run.old-{_gone_pid()}"
    stranger.mkdir()
    (stranger / "notes.txt").write_text("x\n")
    recover(out)
    assert not out.exists() and (stranger / "notes.txt").read_text() == "x\n"
