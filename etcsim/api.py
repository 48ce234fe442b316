"""The Python API: `load`, `run` and `sweep`, for notebooks and scripts.

The command line is a thin layer over these three calls. Errors are the exception classes the
CLI turns into one-line messages (`etcsim.errors`): a bad scenario raises `ScenarioError`, whose
``file`` and ``key`` attributes say where.

Examples
--------
>>> import etcsim
>>> r = etcsim.run("rendezvous", overrides={"rendezvous.threshold.value": 0.2})
>>> r.summary["totals"]["broadcasts"]  # doctest: +SKIP
>>> s = etcsim.sweep("cpf_delay_coordination", grid={"cpf.threshold.c0": [0.002, 0.01]},
...                  out="runs/study")  # doctest: +SKIP
>>> s.plot()  # doctest: +SKIP
"""

from __future__ import annotations

import json
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import pyarrow as pa

from etcsim.errors import ScenarioError
from etcsim.runner import RunResult, simulate
from etcsim.scenario.loader import apply_overrides, load_raw, load_scenario, parse_scenario
from etcsim.scenario.schema import Scenario
from etcsim.shipped import resolve_scenario
from etcsim.threads import limit_threads

__all__ = ["Run", "Sweep", "load", "run", "run_planned_sweep", "sweep"]


def _override_strings(overrides: Mapping[str, object] | None) -> list[str]:
    """``{"a.b": value}`` as the CLI's ``a.b=value`` items (values as JSON, which is YAML)."""
    if overrides is None:
        return []
    if not isinstance(overrides, Mapping):
        raise ScenarioError(
            "<overrides>",
            "",
            f"expected a mapping {{'key.path': value}}, found {type(overrides).__name__}",
        )
    items = []
    for key, value in overrides.items():
        if not isinstance(key, str) or not key:
            raise ScenarioError("<overrides>", str(key), "expected a dotted key path string")
        value = value.tolist() if hasattr(value, "tolist") else value
        try:
            text = json.dumps(value)
        except (TypeError, ValueError):
            raise ScenarioError(
                "<overrides>",
                key,
                "expected a number, string, bool, null, list or mapping of them, found "
                f"{type(value).__name__} {value!r:.60}",
            ) from None
        items.append(f"{key}={text}")
    return items


def load(
    scenario: str | Path,
    *,
    overrides: Mapping[str, object] | None = None,
    seed: int | None = None,
) -> Scenario:
    """Load and validate a scenario.

    Parameters
    ----------
    scenario : str or Path
        A scenario file, or the name of a shipped scenario (``"cpf_delay"``).
    overrides : mapping, optional
        ``{"key.path": value}``, the ``--set`` of the command line.
    seed : int, optional
        Root seed, replacing the scenario's.

    Returns
    -------
    Scenario
        The resolved, typed scenario.

    Raises
    ------
    ScenarioError
        Bad input, with the file, the key and what was expected.
    """
    return load_scenario(resolve_scenario(scenario), _override_strings(overrides), seed)


@dataclass(frozen=True)
class Run:
    """One finished run, in memory: its tables, summary and scenario.

    Attributes
    ----------
    scenario : Scenario
        The resolved scenario.
    events, signals, estimates, records : pyarrow.Table
        The event log, the signals on the output grid, the agents' estimates of their
        neighbours on that grid (one row per t, agent and neighbour; only the key columns with
        ``output.estimates: false``) and the per-event records, as in the run folder
        (``.to_pandas()`` gives a DataFrame when pandas is installed).
    summary : dict
        What ``summary.json`` holds.
    """

    result: RunResult = field(repr=False)

    @property
    def scenario(self) -> Scenario:
        return self.result.scenario

    @property
    def events(self) -> pa.Table:
        return self.result.events

    @property
    def signals(self) -> pa.Table:
        return self.result.signals

    @property
    def estimates(self) -> pa.Table:
        return self.result.estimates

    @property
    def records(self) -> pa.Table:
        return self.result.records

    @property
    def summary(self) -> dict:
        return self.result.summary

    @property
    def metrics(self) -> dict:
        """The model's metrics (``summary["metrics"]``)."""
        return self.result.summary["metrics"]

    def write(self, folder: str | Path) -> Path:
        """Write the run folder (atomically), as ``etcsim run --out folder`` does.

        `folder` must be a new path, an empty folder or an older run folder, which is replaced
        (`etcsim.results.check_out`); anything else raises `ScenarioError` and is left as it
        is: a file, a folder holding other files, the current directory or one above it, or a
        place that cannot be written.
        """
        from etcsim.results import write_run

        return write_run(self.result, Path(folder))

    def figures(self, folder: str | Path) -> list[Path]:
        """Draw the model's figures into `folder`; returns their paths."""
        from etcsim.results import draw_figures

        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        return draw_figures(self.result, folder)

    def __repr__(self) -> str:
        totals = self.summary["totals"]
        return (
            f"Run({self.scenario.name!r}, model={self.scenario.model!r}, "
            f"broadcasts={totals['broadcasts']}, t_end={self.summary['t_end']})"
        )


def run(
    scenario: str | Path | Scenario,
    *,
    overrides: Mapping[str, object] | None = None,
    seed: int | None = None,
    out: str | Path | None = None,
    plot: bool = False,
    progress: bool = False,
) -> Run:
    """Simulate a scenario.

    Parameters
    ----------
    scenario : str, Path or Scenario
        A file, a shipped scenario's name, or a scenario from `load`.
    overrides, seed
        As in `load` (not with a `Scenario`).
    out : str or Path, optional
        Write the run folder there, as the command line does; None keeps everything in memory.
        A new path, an empty folder or an older run folder (replaced); anything else is
        refused before simulating (`Run.write`).
    plot : bool
        Also draw the figures into ``out/figures`` (needs `out`; else use `Run.figures`).
    progress : bool
        Show a progress bar on stderr.

    Returns
    -------
    Run

    Raises
    ------
    ScenarioError
        Bad input; also an `out` that is not a place for a run folder (a file, a folder holding
        anything but a run folder, the current directory or one above it, a place that cannot
        be written), before anything is simulated or touched.
    """
    if isinstance(scenario, Scenario):
        if overrides or seed is not None:
            raise TypeError("overrides and seed apply to a scenario file, not to a Scenario")
    else:
        scenario = load(scenario, overrides=overrides, seed=seed)
    if plot and out is None:
        raise TypeError("plot=True needs out=FOLDER; Run.figures(folder) draws them later")
    if out is not None:
        from etcsim.results import check_out, recover

        recover(check_out(Path(out)))
    with limit_threads():  # etcsim.threads: one BLAS thread unless the user set one
        if progress:
            from tqdm import tqdm

            bar_format = "{l_bar}{bar}| {n:.2f}/{total:.2f} s simulated [{elapsed}<{remaining}]"
            with tqdm(
                total=scenario.horizon,
                delay=2.0,
                file=sys.stderr,
                leave=False,
                bar_format=bar_format,
                disable=None,
            ) as bar:
                result = simulate(scenario, progress=lambda t: bar.update(t - bar.n))
        else:
            result = simulate(scenario)
        if out is not None:
            from etcsim.results import write_run

            write_run(result, Path(out), plot=plot)
    return Run(result)


@dataclass(frozen=True)
class Sweep:
    """A finished sweep: its folder and its summary table (one row per point).

    Attributes
    ----------
    name : str
        The scenario's name.
    folder : Path
        The sweep folder (``summary.parquet``, ``sweep.json``, ``points/``, figures).
    table : pyarrow.Table
        ``summary.parquet``: point id, swept values, seed, totals and metrics.
    ran, skipped : int
        Points run by this call, and points found finished (a resumed sweep).
    """

    name: str
    folder: Path
    table: pa.Table
    ran: int
    skipped: int

    def plot(self, x: str | None = None, y: str | None = None, by: str | None = None):
        """Redraw the sweep's charts with other columns (``etcsim plot``); returns the paths."""
        from etcsim.sweeps.figures import draw_sweep

        return draw_sweep(self.folder, x, y, by)


def sweep(
    scenario: str | Path,
    *,
    out: str | Path,
    grid: Mapping[str, Sequence | str] | None = None,
    zipped: Mapping[str, Sequence | str] | None = None,
    seeds: int | Sequence[int] | str | None = None,
    seed: int | None = None,
    overrides: Mapping[str, object] | None = None,
    workers: int = 1,
    dask: str | None = None,
    progress: bool = False,
    max_points: int | None = None,
) -> Sweep:
    """Run a grid (and/or zip) of overrides times seeds; finished points are skipped.

    Parameters
    ----------
    scenario : str or Path
        A file or a shipped scenario's name; its ``sweep:`` block adds to `grid` and `zipped`.
    out : str or Path
        The sweep folder.
    grid, zipped : mapping, optional
        ``{"key.path": values}``: every combination of the grid's values, or the zipped lists
        together. Values are lists or the CLI's notation (``"logspace(-3, -1, 5)"``).
    seeds : int, sequence of int or str, optional
        A count of seeds spawned from the root seed, or the seeds themselves; default the sweep
        block's, else 1.
    seed : int, optional
        The sweep's root seed (default the scenario's).
    overrides : mapping, optional
        Applied to the scenario before sweeping.
    workers : int
        Worker processes (or Dask workers with ``dask="local"``).
    dask : str, optional
        A Dask scheduler address, or ``"local"`` for a `distributed.LocalCluster`.
    progress : bool
        Show a progress bar on stderr.
    max_points : int, optional
        Refuse a sweep of more points (default `etcsim.sweeps.grid.MAX_POINTS`), counted
        before any is planned.

    Returns
    -------
    Sweep

    Raises
    ------
    KeyboardInterrupt
        On Ctrl-C, after writing ``summary.parquet`` of the points that finished; its message
        says how many.
    """
    return run_planned_sweep(
        scenario,
        _override_strings(overrides),
        {"grid": dict(grid or {}), "zip": dict(zipped or {})},
        seeds,
        seed,
        out,
        workers=workers,
        dask=dask,
        progress=progress,
        max_points=max_points,
        source=("<arguments>", "{option}.{key}", "seeds"),
    )


def run_planned_sweep(
    scenario,
    overrides: Sequence[str],
    given: dict,
    seeds,
    seed: int | None,
    out,
    *,
    workers: int,
    dask: str | None,
    progress: bool,
    max_points: int | None,
    source: tuple[str, str, str],
) -> Sweep:
    """Plan, run and collect a sweep: the common body of `sweep` and ``etcsim sweep``.

    `given` holds the caller's swept values ``{"grid": {key: spec}, "zip": {key: spec}}``
    (lists or range strings), which replace the scenario's ``sweep:`` block key by key, on the
    block's axis (`etcsim.sweeps.grid.merge_axes`); `source` names them in error messages: the
    origin, the key's pattern (``{option}`` and ``{key}`` fields) and the seeds' key. Every
    point is validated before any runs.
    """
    from etcsim.mechanisms import MECHANISMS
    from etcsim.sweeps.grid import MAX_POINTS, block_axes, merge_axes, parse_seeds, plan_points
    from etcsim.sweeps.runner import run_sweep

    limit = max_points or MAX_POINTS
    origin, key_pattern, seeds_key = source
    path = resolve_scenario(scenario)
    file = str(path)
    base = apply_overrides(load_raw(path), overrides)
    parsed = parse_scenario(base, file)
    block = parsed.sweep
    axes, sources = merge_axes(
        block_axes(block, file, limit), given, file, origin, key_pattern, limit
    )
    if not axes["grid"] and not axes["zip"] and seeds is None and block is None:
        raise ScenarioError(
            file, "sweep", "expected a grid, a zip, seeds or a sweep: block, found none"
        )
    if seeds is not None:
        seeds = parse_seeds(seeds, (origin, seeds_key))
    else:
        seeds = parse_seeds(block.seeds, (file, "sweep.seeds")) if block else 1
    root = seed if seed is not None else parsed.seed
    points = plan_points(base, file, axes["grid"], axes["zip"], seeds, root, limit, sources=sources)
    model = base.get("model")
    mechanism = MECHANISMS[model]
    meta = {
        "scenario": base.get("name"),
        "model": model,
        "source": file,
        "keys": [*axes["grid"], *axes["zip"]],
        "zipped": list(axes["zip"]),
        "seeds": seeds,
        "root_seed": root,
        "error_metric": mechanism.error_metric,
        "message_metric": getattr(mechanism, "message_metric", "broadcasts"),
    }
    out = Path(out) if out is not None else Path("runs") / f"{parsed.name}-sweep"
    with limit_threads():
        result = run_sweep(points, out, meta, workers=workers, dask=dask, progress=progress)
    return Sweep(parsed.name, out, result.table, result.ran, result.skipped)
