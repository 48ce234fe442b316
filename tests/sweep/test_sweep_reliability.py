"""Sweeps under interrupts and kills: workers die with the sweep, no point runs twice, bad
ranges and options are one line; command-line keys replace the block's, counts are the work
done, a point missing a table runs again."""

import json
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

import etcsim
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


def _wait(condition) -> None:
    """Poll `condition` until it holds: the test's timeout mark fails a wait that never ends."""
    while not condition():
        time.sleep(0.1)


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
@pytest.mark.timeout(300)
def test_sigint_to_the_parent_cancels_the_queue_and_writes_what_finished(tmp_path, capsys):
    """Exit 130 at once, one line, summary.parquet of the finished points, no worker left;
    the same command then runs only the others."""
    out = tmp_path / "sweep"
    proc = _start(out)
    _wait(lambda: _finished(out) >= 1)
    workers = _children(proc.pid)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate()
    assert proc.returncode == 130
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: interrupted; ")
    finished = _finished(out)
    assert f"{finished} of 8 points finished ({finished} run now, 0 already done)" in lines[0]
    assert finished < 8
    assert pq.read_table(out / "summary.parquet").num_rows == finished
    _wait(lambda: not _alive(workers))  # a worker that outlives the sweep times the test out
    assert cli.main(_sweep_args(out)) == 0
    assert f"({8 - finished} run now, {finished} already done)" in capsys.readouterr().out


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="parent-death signal")
@pytest.mark.timeout(300)
def test_workers_die_with_a_killed_sweep(tmp_path, capsys):
    """SIGKILL of the parent alone: its workers (and the resource tracker) go too, so a
    resumed sweep computes every missing point once."""
    out = tmp_path / "sweep"
    proc = _start(out)
    _wait(lambda: len(_children(proc.pid)) >= 2 and _finished(out) >= 1)
    children = _children(proc.pid)
    proc.kill()
    _, err = proc.communicate()  # EOF once the resource tracker has gone too
    _wait(lambda: not _alive(children))  # a process outliving the sweep times the test out
    assert "leaked semaphore" not in err and "resource_tracker" not in err, err
    finished = _finished(out)
    assert cli.main(_sweep_args(out)) == 0
    assert f"({8 - finished} run now, {finished} already done)" in capsys.readouterr().out


def _write_point(folder: Path, summary: dict) -> None:
    """A finished point folder as `write_run` leaves it: every table, then summary.json."""
    folder.mkdir()
    (folder / "scenario.resolved.yaml").write_text("{}\n")
    for name in ("events", "signals", "estimates", "records"):
        pq.write_table(pa.table({"t": [0.0]}), folder / f"{name}.parquet")
    (folder / "summary.json").write_text(json.dumps(summary))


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
        _write_point(folder, {"totals": {}, "metrics": {"m": 1}})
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
@pytest.mark.timeout(60)  # refused before planning: 1e9 points would take far longer
def test_bad_sweep_input_is_one_line_exit_2(tmp_path, capsys, extra, expected):
    assert cli.main(["sweep", "rendezvous", "--out", str(tmp_path / "s"), *extra]) == 2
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


RENDEZVOUS = ["--set", "horizon=2", "--workers", "1"]
ZIP_BLOCK = "zip: {rendezvous.gain: [1, 2], rendezvous.threshold.value: [0.1, 0.2]}"
GRID_BLOCK = "grid: {rendezvous.gain: [1, 2, 3]}"


def _block_scenario(tmp_path: Path, block: str) -> Path:
    """rendezvous with a ``sweep:`` block."""
    path = tmp_path / "s.yaml"
    path.write_text(f"extends: {SCENARIOS / 'rendezvous.yaml'}\nsweep: {{{block}}}\n")
    return path


def _columns(out: Path, *names: str) -> list[tuple]:
    table = pq.read_table(out / "summary.parquet")
    return list(zip(*(table.column(n).to_pylist() for n in names), strict=True))


def _point_folders(out: Path) -> int:
    return sum(p.is_dir() for p in (out / "points").iterdir())


@pytest.mark.parametrize(
    ("block", "extra", "rows"),
    [
        (ZIP_BLOCK, ["--grid", "rendezvous.gain=3,7"], [(3, 0.1), (7, 0.2)]),
        (ZIP_BLOCK, ["--zip", "rendezvous.gain=3,7"], [(3, 0.1), (7, 0.2)]),
        (GRID_BLOCK, ["--grid", "rendezvous.gain=4,5"], [(4,), (5,)]),
        (
            GRID_BLOCK,
            ["--zip", "rendezvous.gain=4,5", "--zip", "rendezvous.threshold.value=0.1,0.2"],
            [(4, 0.1), (5, 0.2)],
        ),
    ],
    ids=[
        "grid-key-the-block-zips",
        "zip-key-the-block-zips",
        "grid-key",
        "zip-key-the-block-grids",
    ],
)
def test_a_command_line_key_replaces_the_block_s_values(tmp_path, capsys, block, extra, rows):
    """The block's values of a key given on the command line are gone, not multiplied in: a
    --grid key the block zips stays zipped with the block's other keys, a --zip key is zipped
    (taken out of the block's grid); the counts, folders and rows are the given values'."""
    out = tmp_path / "o"
    args = ["sweep", str(_block_scenario(tmp_path, block)), "--out", str(out), *extra]
    assert cli.main([*args, *RENDEZVOUS]) == 0
    assert "rendezvous: 2 points (2 run now, 0 already done)" in capsys.readouterr().out
    assert _point_folders(out) == 2
    swept = json.loads((out / "sweep.json").read_text())["keys"]
    assert swept == ["rendezvous.gain", "rendezvous.threshold.value"][: len(rows[0])]
    assert _columns(out, *swept) == rows


def test_the_printed_counts_are_the_command_line_s_points(tmp_path, capsys):
    """--grid k_c=-1,7 used to print "4 points (4 run now)" and write 2 folders: now the
    points printed are the points written, each once in the summary."""
    out = tmp_path / "o"
    args = ["sweep", str(_block_scenario(tmp_path, ZIP_BLOCK)), "--out", str(out)]
    args += ["--grid", "rendezvous.gain=3,7", *RENDEZVOUS]
    assert cli.main(args) == 0
    assert "rendezvous: 2 points (2 run now, 0 already done)" in capsys.readouterr().out
    table = pq.read_table(out / "summary.parquet")
    assert table.num_rows == 2 and len(set(table.column("point").to_pylist())) == 2
    assert cli.main(args) == 0
    assert "rendezvous: 2 points (0 run now, 2 already done)" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("block", "extra", "expected"),
    [
        (
            ZIP_BLOCK,
            ["--grid", "rendezvous.gain=-1,7"],
            "s.yaml: rendezvous.gain: expected a value > 0.0, found -1.0 (sweep point "
            "rendezvous.gain=-1, rendezvous.threshold.value=0.1)",
        ),
        (
            GRID_BLOCK,
            ["--grid", "rendezvous.gain=2,-1"],
            "s.yaml: rendezvous.gain: expected a value > 0.0, found -1.0 (sweep point "
            "rendezvous.gain=-1)",
        ),
        (
            ZIP_BLOCK,
            ["--grid", "rendezvous.gain=1,2,3"],
            "<command line>: --grid rendezvous.gain: expected 2 values, as many as "
            "sweep.zip.rendezvous.threshold.value of ",
        ),
        (
            "",
            ["--zip", "rendezvous.gain=1,2", "--zip", "rendezvous.threshold.value=0.1"],
            "<command line>: --zip rendezvous.threshold.value: expected 2 values, as many as "
            "--zip rendezvous.gain which it is zipped with, found 1",
        ),
        (
            "zip: {rendezvous.gain: [1, 2], rendezvous.threshold.value: [0.1]}",
            [],
            "s.yaml: sweep.zip.rendezvous.threshold.value: expected 2 values, as many as "
            "sweep.zip.rendezvous.gain which it is zipped with, found 1",
        ),
        (
            "",
            ["--grid", "rendezvous.gain=1,1.0"],
            "<command line>: --grid rendezvous.gain: expected distinct sweep points, found "
            "rendezvous.gain=1 and rendezvous.gain=1.0, which resolve to one scenario",
        ),
        (
            "",
            ["--grid", "rendezvous.gain=1", "--zip", "rendezvous.gain=2"],
            "<command line>: --zip rendezvous.gain: expected each key once, found it also as "
            "--grid rendezvous.gain",
        ),
        (
            "",
            ["--grid", "rendezvous.gain=1", "--grid", "rendezvous.gain=2"],
            "<command line>: --grid rendezvous.gain: expected each key once, found it twice",
        ),
    ],
    ids=[
        "bad-value-in-the-block-zip",
        "bad-value-in-the-block-grid",
        "longer-than-the-block-zip",
        "command-line-zip-lengths",
        "block-zip-lengths",
        "one-point-twice",
        "grid-and-zip",
        "grid-twice",
    ],
)
def test_swept_keys_are_checked_before_any_point_runs(tmp_path, capsys, block, extra, expected):
    """Every swept value is validated, and zipped lengths blame where the values came from:
    one line, exit status 2, no point folder."""
    out = tmp_path / "o"
    args = ["sweep", str(_block_scenario(tmp_path, block)), "--out", str(out), *extra]
    assert cli.main([*args, *RENDEZVOUS]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("error: ") and expected in err[0], err
    assert not out.exists()


def test_api_keys_replace_the_block_s_too(tmp_path):
    """``grid=`` of `etcsim.sweep` follows the command line's rule; its errors name the
    arguments."""
    path = _block_scenario(tmp_path, ZIP_BLOCK)
    overrides = {"horizon": 2.0}
    s = etcsim.sweep(
        path, out=tmp_path / "o", grid={"rendezvous.gain": [3, 7]}, overrides=overrides
    )
    assert (s.ran, s.skipped, s.table.num_rows) == (2, 0, 2)
    assert s.table.column("rendezvous.gain").to_pylist() == [3, 7]
    with pytest.raises(etcsim.ScenarioError, match=r"^error: <arguments>: zip\.rendezvous\.gain: "):
        etcsim.sweep(path, out=tmp_path / "p", zipped={"rendezvous.gain": [1]}, overrides=overrides)


@pytest.mark.parametrize("table", ["events", "signals", "estimates", "records"])
def test_a_point_missing_a_table_runs_again(tmp_path, capsys, table):
    """summary.json alone is not a finished point: the resumed sweep recomputes it (it used to
    count it done, then fail on the missing events.parquet with a traceback)."""
    out = tmp_path / "o"
    args = ["sweep", "rendezvous", "--out", str(out), "--grid", "rendezvous.gain=1,2", *RENDEZVOUS]
    assert cli.main(args) == 0
    lost = next((out / "points").glob(f"*/{table}.parquet"))
    lost.unlink()
    capsys.readouterr()
    assert cli.main(args) == 0
    assert "2 points (1 run now, 1 already done)" in capsys.readouterr().out
    assert pq.read_table(lost).num_rows > 0


def test_a_point_computed_meanwhile_by_another_sweep_is_not_run_now(tmp_path, capsys, monkeypatch):
    """Counts are the work this sweep did: a point another process finished while this one
    waited for it is "already done"."""
    real, raced = runner.run_point, []

    def racing(resolved, folder, claimant=""):
        if not raced:  # another sweep on the same folder gets there first
            raced.append(real(resolved, folder, "another sweep"))
        return real(resolved, folder, claimant)

    monkeypatch.setattr(runner, "run_point", racing)
    args = ["sweep", "rendezvous", "--out", str(tmp_path / "o"), *RENDEZVOUS]
    assert cli.main([*args, "--grid", "rendezvous.gain=1,2,3"]) == 0
    assert "rendezvous: 3 points (2 run now, 1 already done)" in capsys.readouterr().out


def test_an_interrupted_sweep_counts_only_its_own_work(tmp_path, capsys, monkeypatch):
    """Ctrl-C on the third point of four, one of them finished by an earlier sweep: "2 of 4
    finished (1 run now, 1 already done)", and the summary holds those 2."""
    out = tmp_path / "o"
    args = ["sweep", "rendezvous", "--out", str(out), *RENDEZVOUS]
    assert cli.main([*args, "--grid", "rendezvous.gain=1"]) == 0
    real, calls = runner.run_point, []

    def interrupted(resolved, folder, claimant=""):
        calls.append(folder)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(resolved, folder, claimant)

    monkeypatch.setattr(runner, "run_point", interrupted)
    capsys.readouterr()
    assert cli.main([*args, "--grid", "rendezvous.gain=1,2,3,4"]) == 130
    (line,) = capsys.readouterr().err.splitlines()
    assert "2 of 4 points finished (1 run now, 1 already done)" in line, line
    assert pq.read_table(out / "summary.parquet").num_rows == 2


def test_plot_errors_are_one_clean_line(tmp_path, capsys):
    """An unknown column is one ``error:``, not one nested in another; a point that lost its
    events.parquet is one line too, not a FileNotFoundError traceback."""
    out = tmp_path / "o"
    args = ["sweep", "rendezvous", "--out", str(out), "--grid", "rendezvous.gain=1,2", *RENDEZVOUS]
    assert cli.main(args) == 0
    capsys.readouterr()
    assert cli.main(["plot", str(out), "--x", "no_such_column"]) == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert line.count("error:") == 1 and line.startswith(f"error: {out / 'summary.parquet'}: --x:")
    assert line.endswith("found 'no_such_column'")
    lost = next((out / "points").glob("*/events.parquet"))
    lost.unlink()
    assert cli.main(["plot", str(out)]) == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert line == f"error: {out}: expected a complete sweep folder, found no {lost}"
