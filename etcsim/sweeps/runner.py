"""Running a sweep: one run folder per point, executors behind `concurrent.futures`, resume.

Each point runs in a worker from its resolved scenario text alone (`run_point`): the worker
parses it, builds its own behaviours and CasADi solvers, simulates and writes
``DIR/points/<point-id>/`` atomically; no solver object ever crosses a process. A point whose
folder holds a readable ``summary.json`` and every table its scenario writes is finished and
skipped, so a killed sweep resumes where it stopped; any other runs again.
``DIR/summary.parquet`` gathers every point's summary in point order, whatever the executor
and the order of completion.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import ctypes
import json
import multiprocessing
import os
import signal
import sys
import uuid
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
import yaml

from etcsim.errors import ScenarioError
from etcsim.network.summary import sweep_columns
from etcsim.sweeps.grid import SweepPoint

__all__ = ["SweepResult", "computed_by", "executor", "run_point", "run_sweep", "summary_table"]


def run_point(resolved: str, folder: str, claimant: str = "") -> dict:
    """Worker entry point: simulate one resolved scenario and write its run folder.

    The point is claimed first with an exclusive lock on ``<folder>.lock`` (`_claimed`), so two
    processes never compute one point: one that finds the point finished once it holds the
    lock (another process wrote it meanwhile) returns that summary. One that computes it
    writes `claimant` into the lock file first, so its sweep counts the points it computed
    (`computed_by`), even those whose result it never received (an interrupted sweep).
    """
    from etcsim.results import write_run
    from etcsim.runner import simulate
    from etcsim.scenario.loader import parse_scenario

    lock = Path(f"{folder}.lock")
    with _claimed(lock) as fd:
        done = _finished(Path(folder), resolved)
        if done is not None:
            return done
        os.ftruncate(fd, 0)
        os.lseek(fd, 0, os.SEEK_SET)
        os.write(fd, claimant.encode())
        scenario = parse_scenario(
            yaml.safe_load(resolved), str(Path(folder) / "scenario.resolved.yaml")
        )
        result = simulate(scenario)
        write_run(result, Path(folder))
        return result.summary


@contextlib.contextmanager
def _claimed(lock: Path):
    """Hold an exclusive `fcntl.flock` on `lock` (waiting for it); released on exit or death.

    Yields the lock file's descriptor. A lock dies with its holder, so a killed sweep never
    leaves a point claimed. Where `fcntl` is missing (Windows) points are not claimed.
    """
    fd = os.open(lock, os.O_CREAT | os.O_RDWR, 0o644)
    try:
        try:
            import fcntl
        except ImportError:  # pragma: no cover - not POSIX
            pass
        else:
            fcntl.flock(fd, fcntl.LOCK_EX)
        yield fd
    finally:
        os.close(fd)


def computed_by(folder: Path) -> str:
    """The claimant that computed the point `folder` (`run_point`), or "" if unknown."""
    try:
        return Path(f"{folder}.lock").read_text()
    except (OSError, UnicodeDecodeError):
        return ""


_PR_SET_PDEATHSIG = 1


def _worker_start(parent: int) -> None:
    """Initializer of pool workers: they die with the sweep, and leave Ctrl-C to it.

    SIGINT is ignored: the parent alone decides, cancelling the queued points at once. On
    Linux the kernel sends SIGKILL to the worker when its parent dies (``PR_SET_PDEATHSIG``),
    so a killed sweep leaves no worker running; a parent already gone ends the worker now.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    if os.getppid() != parent:
        os._exit(1)


@contextlib.contextmanager
def _single_threaded_children():
    """Start worker processes with one BLAS/OpenMP thread each, unless the user chose otherwise.

    Each worker is one point's whole simulation; threaded BLAS inside every worker
    oversubscribes the cores (measured on 2 cores: 1.55x instead of 1.97x with 2 workers).
    Children read these variables when they start, so they are set only while workers spawn
    (the policy is `etcsim.threads`).
    """
    from etcsim.threads import one_thread_environment

    with one_thread_environment():
        yield


@contextlib.contextmanager
def executor(workers: int, dask: str | None):
    """A `concurrent.futures.Executor`: a spawn process pool, or a Dask client's executor.

    ``dask="local"`` starts a `distributed.LocalCluster` of `workers` single-threaded worker
    processes; any other string is a scheduler address.
    """
    with _single_threaded_children():
        with _executor(workers, dask) as pool:
            yield pool


DASK_CONNECT_TIMEOUT = 10.0
"""Seconds to reach a Dask scheduler before giving up with one line."""


def _start_quiet_resource_tracker() -> None:
    """Start multiprocessing's resource tracker, unless running, without its leak warning.

    The pool's two queues hold five named POSIX semaphores (their locks and the call queue's
    bound): under the spawn start method each worker opens them by name, so they are
    registered with the tracker, a process that unlinks what is left when the sweep ends. A
    SIGKILLed sweep cannot unregister them; the tracker unlinks them and warns "There appear
    to be 5 leaked semaphore objects", noise after a kill. The tracker takes its warning
    filters from the ``-W`` options of the process that starts it, hence the option added
    while it starts (the filters of this process are not changed). A tracker already started
    by other code in this process keeps its own filters.
    """
    if os.name != "posix":  # pragma: no cover - no semaphore names to track
        return
    from multiprocessing import resource_tracker

    option = "ignore:resource_tracker:UserWarning"
    sys.warnoptions.append(option)
    try:
        resource_tracker.ensure_running()
    finally:
        sys.warnoptions.remove(option)


@contextlib.contextmanager
def _executor(workers: int, dask: str | None):
    if dask is None:
        _start_quiet_resource_tracker()
        context = multiprocessing.get_context("spawn")
        pool = cf.ProcessPoolExecutor(
            max_workers=workers,
            mp_context=context,
            initializer=_worker_start,
            initargs=(os.getpid(),),
        )
        try:
            yield pool
        except BaseException:
            # Interrupted or failed: drop the queue now, and stop the points still running
            # rather than wait for them (a half-written point folder is cleaned on resume).
            # NOTE: the pool's worker processes are only reachable through this attribute,
            # which shutdown clears.
            processes = list((getattr(pool, "_processes", None) or {}).values())
            pool.shutdown(wait=False, cancel_futures=True)
            for process in processes:
                process.terminate()
            raise
        pool.shutdown(wait=True)
        return
    from distributed import Client, LocalCluster

    cluster = None
    if dask == "local":
        cluster = LocalCluster(
            n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None
        )
        client = Client(cluster)
    else:
        try:
            client = Client(dask, timeout=DASK_CONNECT_TIMEOUT)
        except (OSError, TimeoutError) as exc:
            raise ScenarioError(
                "<command line>",
                "--dask",
                f"expected a reachable Dask scheduler, found none at {dask!r} within "
                f"{DASK_CONNECT_TIMEOUT:g} s ({type(exc).__name__})",
            ) from None
    pool = client.get_executor()
    try:
        yield pool
    except BaseException:
        pool.shutdown(wait=False)  # cancels the futures not yet finished
        raise
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


@dataclass(frozen=True)
class SweepResult:
    """What a sweep did: its folder, its points, how many it ran and how many were done.

    `ran` counts the points this sweep computed; `skipped` the others, found finished at the
    start or computed meanwhile by another process sharing the folder.
    """

    out: Path
    points: list[SweepPoint]
    ran: int
    skipped: int
    table: pa.Table


def _cell(value):
    return (
        value if isinstance(value, int | float | str | bool) or value is None else json.dumps(value)
    )


def summary_table(points: Sequence[SweepPoint], summaries: Sequence[dict]) -> pa.Table:
    """One row per point: id, swept values, seed, totals and every metric; with a MAC also the
    network totals as ``net_<key>`` and ``net_delay_bound`` (spec 07 §10.1)."""
    rows = []
    for point, summary in zip(points, summaries, strict=True):
        row = {"point": point.id}
        row.update({key: _cell(value) for key, value in point.values.items()})
        row["seed"] = point.seed
        row.update(summary["totals"])
        row.update({k: _cell(v) for k, v in summary["metrics"].items()})
        if "network" in summary:  # a run with a MAC (spec 07 §10.1)
            row.update(sweep_columns(summary["network"]))
        rows.append(row)
    names = list(dict.fromkeys(name for row in rows for name in row))
    return pa.table({name: pa.array([row.get(name) for row in rows]) for name in names})


def _write_atomically(path: Path, write) -> None:
    tmp = path.with_name(f".{path.name}.partial-{os.getpid()}")
    write(tmp)
    os.replace(tmp, path)


def run_sweep(
    points: Sequence[SweepPoint],
    out: Path,
    meta: dict,
    *,
    workers: int = 1,
    dask: str | None = None,
    progress: bool = True,
) -> SweepResult:
    """Run the unfinished points, then write ``summary.parquet``, ``sweep.json`` and figures.

    Parameters
    ----------
    points : sequence of SweepPoint
        From `etcsim.sweeps.grid.plan_points`.
    out : Path
        The sweep folder.
    meta : dict
        Written to ``sweep.json``: scenario, model, swept keys, seeds, default axes.
    workers : int
        Worker processes (process pool or LocalCluster); with 1 and no Dask the points run in
        this process.
    dask : str, optional
        ``"local"`` or a Dask scheduler address.
    progress : bool
        Show a progress bar over points with an estimate of the time left.
    """
    from tqdm import tqdm

    from etcsim.results import recover
    from etcsim.sweeps.figures import draw_sweep

    out = Path(out)
    folder = out / "points"
    folder.mkdir(parents=True, exist_ok=True)
    for p in points:
        recover(folder / p.id)  # hidden folders of writers that were killed
    summaries = {p.id: _finished(folder / p.id, p.resolved) for p in points}
    todo = [p for p in points if summaries[p.id] is None]
    claimant = f"{os.getpid()}-{uuid.uuid4().hex}"
    bar = tqdm(
        total=len(points),
        initial=len(points) - len(todo),
        unit="point",
        disable=not progress or None,
        desc="sweep",
        leave=False,
    )

    def collect() -> int:
        """Read the points of `todo` back from disk; how many this sweep computed."""
        summaries.update({p.id: _finished(folder / p.id, p.resolved) for p in todo})
        return sum(
            summaries[p.id] is not None and computed_by(folder / p.id) == claimant for p in todo
        )

    try:
        with bar:
            _run_points(todo, folder, workers, dask, bar, claimant)
    except KeyboardInterrupt:
        ran = collect()
        done = [p for p in points if summaries[p.id] is not None]
        if done:
            _write_summary(out, done, summaries, meta)
        raise KeyboardInterrupt(
            f"{len(done)} of {len(points)} points finished ({ran} run now, {len(done) - ran} "
            f"already done), their summary in {out / 'summary.parquet'}; the same command "
            "resumes the sweep"
        ) from None
    ran = collect()
    table = _write_summary(out, points, summaries, meta)
    draw_sweep(out)
    return SweepResult(out, list(points), ran, len(points) - ran, table)


_TABLES = ("events", "signals", "records")
"""The tables of every run folder (`etcsim.results.write_run`); ``estimates`` unless
``output.estimates`` is false."""


def _finished(point: Path, resolved: str) -> dict | None:
    """The summary of a finished point, or None: missing, damaged or missing a table (the
    point runs again). `resolved` is the point's scenario, which says what tables it writes."""
    try:
        summary = json.loads((point / "summary.json").read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(summary, dict) or not {"totals", "metrics"} <= summary.keys():
        return None
    output = (yaml.safe_load(resolved) or {}).get("output") or {}
    tables = _TABLES + (("estimates",) if output.get("estimates", True) else ())
    try:
        for name in tables:
            pq.read_metadata(point / f"{name}.parquet")
    except (OSError, pa.ArrowInvalid):
        return None
    if not (point / "scenario.resolved.yaml").is_file():
        return None
    return summary


def _run_points(
    todo: Sequence[SweepPoint], folder: Path, workers: int, dask, bar, claimant: str
) -> None:
    """Run `todo` here (one worker, no Dask) or on an executor, advancing `bar` per point."""
    if todo and workers == 1 and dask is None:
        # One worker: the points run here, in order. No process starts, and a script or a
        # notebook that runs the sweep is not re-imported by spawned children.
        for p in todo:
            run_point(p.resolved, str(folder / p.id), claimant)
            bar.update(1)
    elif todo:
        with executor(workers, dask) as pool:
            futures = [
                pool.submit(run_point, p.resolved, str(folder / p.id), claimant) for p in todo
            ]
            for future in cf.as_completed(futures):
                future.result()
                bar.update(1)


def _write_summary(
    out: Path, points: Sequence[SweepPoint], summaries: dict[str, dict], meta: dict
) -> pa.Table:
    """``summary.parquet`` of `points` (their `summaries` by id, read from disk) and
    ``sweep.json``, atomically."""
    table = summary_table(points, [summaries[p.id] for p in points])
    _write_atomically(out / "summary.parquet", lambda tmp: pq.write_table(table, tmp))
    _write_atomically(out / "sweep.json", lambda tmp: tmp.write_text(json.dumps(meta, indent=2)))
    return table
