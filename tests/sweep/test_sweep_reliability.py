"""Sweeps under interrupts and kills: workers die with the sweep, no point runs twice, bad
ranges and options are one line."""

import json
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from etcsim import cli
from etcsim.sweeps import runner
from tests.conftest import SCENARIOS

POINTS = "cpf.threshold.c0=0.002,0.003,0.005,0.01,0.02,0.03,0.05,0.08"


def _sweep_args(out: Path, workers: int = 2) -> list[str]:
    path = str(SCENARIOS / "cpf_delay_coordination.yaml")
    return ["sweep", path, "--out", str(out), "--grid", POINTS, "--workers", str(workers)] + [
        "--set",
        "horizon=150",
    ]


def _children(pid: int) -> set[int]:
    """Live child processes of `pid` (Linux /proc)."""
    out = set()
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                out.add(int(entry.name))
    return out


def _alive(pids: set[int]) -> set[int]:
    alive = set()
    for pid in pids:
        try:
            state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            continue
        if state != "Z":
            alive.add(pid)
    return alive


def _wait(condition, timeout: float) -> bool:
    deadline = time.time() + timeout
    while time.time() < deadline:
        if condition():
            return True
        time.sleep(0.1)
    return condition()


def _finished(out: Path) -> int:
    return len(list((out / "points").glob("*/summary.json"))) if (out / "points").is_dir() else 0


def _start(out: Path) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "etcsim", *_sweep_args(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_sigint_to_the_parent_cancels_the_queue_and_writes_what_finished(tmp_path, capsys):
    """Exit 130 at once, one line, summary.parquet of the finished points, no worker left;
    the same command then runs only the others."""
    out = tmp_path / "sweep"
    proc = _start(out)
    assert _wait(lambda: _finished(out) >= 1, 120)
    workers = _children(proc.pid)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=20)
    assert proc.returncode == 130
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: interrupted; ")
    finished = _finished(out)
    assert f"{finished} of 8 points finished" in lines[0] and finished < 8
    assert pq.read_table(out / "summary.parquet").num_rows == finished
    assert _wait(lambda: not _alive(workers), 10), "workers outlived the sweep"
    assert cli.main(_sweep_args(out)) == 0
    assert f"({8 - finished} run now, {finished} already done)" in capsys.readouterr().out


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="parent-death signal")
def test_workers_die_with_a_killed_sweep(tmp_path, capsys):
    """SIGKILL of the parent alone: its workers (and the resource tracker) go too, so a
    resumed sweep computes every missing point once."""
    out = tmp_path / "sweep"
    proc = _start(out)
    assert _wait(lambda: len(_children(proc.pid)) >= 2 and _finished(out) >= 1, 120)
    children = _children(proc.pid)
    proc.kill()
    proc.communicate(timeout=20)
    assert _wait(lambda: not _alive(children), 10), "processes outlived the killed sweep"
    finished = _finished(out)
    assert cli.main(_sweep_args(out)) == 0
    assert f"({8 - finished} run now, {finished} already done)" in capsys.readouterr().out


def test_a_claimed_point_is_computed_once(tmp_path, monkeypatch):
    """A process that finds a point claimed waits, then returns the other's summary."""
    folder = tmp_path / "points" / "abc"
    lock = Path(f"{folder}.lock")
    lock.parent.mkdir(parents=True)
    got = []
    monkeypatch.setattr("etcsim.runner.simulate", lambda s: pytest.fail("simulated twice"))
    with runner._claimed(lock):
        thread = threading.Thread(target=lambda: got.append(runner.run_point("{}", str(folder))))
        thread.start()
        time.sleep(0.3)
        assert thread.is_alive(), "the second process did not wait for the claim"
        folder.mkdir()
        (folder / "summary.json").write_text(json.dumps({"totals": {}, "metrics": {"m": 1}}))
    thread.join(5)
    assert got == [{"totals": {}, "metrics": {"m": 1}}]


def test_a_damaged_point_summary_runs_that_point_again(tmp_path, capsys):
    out = tmp_path / "sweep"
    args = ["sweep", "rendezvous", "--out", str(out), "--grid", "rendezvous.gain=1,2"]
    args += ["--workers", "1", "--set", "horizon=2"]
    assert cli.main(args) == 0
    damaged = next((out / "points").glob("*/summary.json"))
    damaged.write_text('{"totals": {"broadcasts"')
    capsys.readouterr()
    assert cli.main(args) == 0
    assert "(1 run now, 1 already done)" in capsys.readouterr().out
    assert json.loads(damaged.read_text())["totals"]["broadcasts"] > 0


@pytest.mark.parametrize(
    ("extra", "expected"),
    [
        (["--grid", "rendezvous.gain=range(1,3,0)"], "expected a nonzero step"),
        (["--grid", "rendezvous.gain=range(3,1)"], "expected a range with values"),
        (["--grid", "rendezvous.gain=range(nan)"], "expected finite numbers"),
        (["--grid", "rendezvous.gain=linspace(0.001, 0.01, 1e9)"], "expected at most 100000"),
        (["--seeds", "1000000000"], "--max-points: expected at most 100000 sweep points"),
        (["--grid", "rendezvous.gain=1,2,3", "--max-points", "2"], "found 3 (grid x zip x"),
        (["--seeds", "2", "--workers", "0"], "--workers: expected an integer >= 1, found 0"),
        (["--seeds", "2", "--no-such-option"], "unrecognized arguments: --no-such-option"),
    ],
)
def test_bad_sweep_input_is_one_line_exit_2(tmp_path, capsys, extra, expected):
    start = time.perf_counter()
    assert cli.main(["sweep", "rendezvous", "--out", str(tmp_path / "s"), *extra]) == 2
    assert time.perf_counter() - start < 10, "refused only after planning"
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("error: ") and expected in err[0], err


def test_an_unreachable_dask_scheduler_is_one_line(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(runner, "DASK_CONNECT_TIMEOUT", 1.0)
    args = ["sweep", "rendezvous", "--out", str(tmp_path / "s"), "--seeds", "1"]
    assert cli.main([*args, "--dask", "tcp://127.0.0.1:9"]) == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert line.startswith("error: <command line>: --dask: expected a reachable Dask scheduler")


def test_plot_refuses_what_is_not_a_sweep_folder(tmp_path, capsys):
    assert cli.main(["plot", str(tmp_path)]) == 2
    assert (
        "expected a sweep folder, found no summary.parquet, sweep.json" in capsys.readouterr().err
    )
    (tmp_path / "summary.parquet").write_text("not parquet")
    (tmp_path / "sweep.json").write_text("{}")
    assert cli.main(["plot", str(tmp_path)]) == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert line.startswith(f"error: {tmp_path}: expected a readable sweep folder")
