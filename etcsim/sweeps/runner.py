"""Running a sweep: one run folder per point, executors behind `concurrent.futures`, resume.

Each point runs in a worker from its resolved scenario text alone (`run_point`): the worker
parses it, builds its own behaviours and CasADi solvers, simulates and writes
``DIR/points/<point-id>/`` atomically; no solver object ever crosses a process. A point whose
folder holds a ``summary.json`` is finished and skipped, so a killed sweep resumes where it
stopped. ``DIR/summary.parquet`` gathers every point's summary in point order, whatever the
executor and the order of completion.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import json
import multiprocessing
import os
import shutil
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
import yaml

from etcsim.sweeps.grid import SweepPoint

__all__ = ["SweepResult", "executor", "run_point", "run_sweep", "summary_table"]


def run_point(resolved: str, folder: str) -> dict:
    """Worker entry point: simulate one resolved scenario and write its run folder."""
    from etcsim.results import write_run
    from etcsim.runner import simulate
    from etcsim.scenario.loader import parse_scenario

    scenario = parse_scenario(
        yaml.safe_load(resolved), str(Path(folder) / "scenario.resolved.yaml")
    )
    result = simulate(scenario)
    write_run(result, Path(folder))
    return result.summary


_THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


@contextlib.contextmanager
def _single_threaded_children():
    """Start worker processes with one BLAS/OpenMP thread each, unless the user chose otherwise.

    Each worker is one point's whole simulation; threaded BLAS inside every worker
    oversubscribes the cores (measured on 2 cores: 1.55x instead of 1.97x with 2 workers).
    Children read these variables when they start, so they are set only while workers spawn.
    """
    saved = {name: os.environ.get(name) for name in _THREAD_VARIABLES}
    for name in _THREAD_VARIABLES:
        os.environ.setdefault(name, "1")
    try:
        yield
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


@contextlib.contextmanager
def executor(workers: int, dask: str | None):
    """A `concurrent.futures.Executor`: a spawn process pool, or a Dask client's executor.

    ``dask="local"`` starts a `distributed.LocalCluster` of `workers` single-threaded worker
    processes; any other string is a scheduler address.
    """
    with _single_threaded_children():
        with _executor(workers, dask) as pool:
            yield pool


@contextlib.contextmanager
def _executor(workers: int, dask: str | None):
    if dask is None:
        context = multiprocessing.get_context("spawn")
        with cf.ProcessPoolExecutor(max_workers=workers, mp_context=context) as pool:
            yield pool
        return
    from distributed import Client, LocalCluster

    cluster = None
    if dask == "local":
        cluster = LocalCluster(
            n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None
        )
        client = Client(cluster)
    else:
        client = Client(dask)
    try:
        yield client.get_executor()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


@dataclass(frozen=True)
class SweepResult:
    """What a sweep did: its folder, its points, how many ran now and how many were skipped."""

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
    """One row per point: id, swept values, seed, totals and every metric."""
    rows = []
    for point, summary in zip(points, summaries, strict=True):
        row = {"point": point.id}
        row.update({key: _cell(value) for key, value in point.values.items()})
        row["seed"] = point.seed
        row.update(summary["totals"])
        row.update({k: _cell(v) for k, v in summary["metrics"].items()})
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

    from etcsim.sweeps.figures import draw_sweep

    out = Path(out)
    folder = out / "points"
    folder.mkdir(parents=True, exist_ok=True)
    for stale in folder.glob(".*.partial-*"):
        shutil.rmtree(stale, ignore_errors=True)
    todo = [p for p in points if not (folder / p.id / "summary.json").is_file()]
    skipped = len(points) - len(todo)
    bar = tqdm(
        total=len(points),
        initial=skipped,
        unit="point",
        disable=not progress or None,
        desc="sweep",
        leave=False,
    )
    with bar:
        if todo and workers == 1 and dask is None:
            # One worker: the points run here, in order. No process starts, and a script or a
            # notebook that runs the sweep is not re-imported by spawned children.
            for p in todo:
                run_point(p.resolved, str(folder / p.id))
                bar.update(1)
        elif todo:
            with executor(workers, dask) as pool:
                futures = [pool.submit(run_point, p.resolved, str(folder / p.id)) for p in todo]
                for future in cf.as_completed(futures):
                    future.result()
                    bar.update(1)
    summaries = [json.loads((folder / p.id / "summary.json").read_text()) for p in points]
    table = summary_table(points, summaries)
    _write_atomically(out / "summary.parquet", lambda tmp: pq.write_table(table, tmp))
    _write_atomically(out / "sweep.json", lambda tmp: tmp.write_text(json.dumps(meta, indent=2)))
    draw_sweep(out)
    return SweepResult(out, list(points), len(todo), skipped, table)
