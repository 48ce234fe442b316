"""The run folder, written atomically.

Layout (the contract later tools read)::

    DIR/scenario.resolved.yaml   the fully resolved scenario; ``etcsim run`` accepts it as is
    DIR/events.parquet           t, kind (broadcast/deliver/drop/stale), agent, peer, seq, ...
    DIR/signals.parquet          t, agent and the mechanism's signals on the output grid
    DIR/estimates.parquet        t, agent, neighbour and the agent's estimate of that neighbour
                                 on the output grid (only with ``output.estimates``)
    DIR/records.parquet          t, agent, hook and the values that exist only at events
    DIR/summary.json             totals, per-agent counts and inter-event times, metrics
    DIR/figures/*.png            with --plot

``estimates.parquet`` is there exactly when ``output.estimates`` is true, with only its key
columns when the model holds no estimates (continuous communication, ranging): its absence says
that estimates were not recorded, not that there were none.

Everything is written into a hidden sibling folder that is renamed into place at the end, so
an interrupted run never leaves a folder that looks complete, and a previous folder of the same
name survives until the new one is whole.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pyarrow.parquet as pq

from etcsim.models import MODELS
from etcsim.runner import RunResult, simulate
from etcsim.scenario.loader import dump_scenario

__all__ = ["draw_figures", "recover", "write_run"]


def write_run(result: RunResult, out: Path, *, plot: bool = False) -> Path:
    """Write the run folder of `result` at `out`, atomically; returns `out`."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    recover(out)
    tmp = out.parent / f".{out.name}.partial-{os.getpid()}"
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir()
    try:
        (tmp / "scenario.resolved.yaml").write_text(dump_scenario(result.scenario))
        pq.write_table(result.events, tmp / "events.parquet")
        pq.write_table(result.signals, tmp / "signals.parquet")
        if result.scenario.output.estimates:
            pq.write_table(result.estimates, tmp / "estimates.parquet")
        pq.write_table(result.records, tmp / "records.parquet")
        if plot:
            figures = tmp / "figures"
            figures.mkdir()
            draw_figures(result, figures)
        (tmp / "summary.json").write_text(json.dumps(result.summary, indent=2) + "\n")
        _swap_into_place(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return out


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def recover(out: Path) -> None:
    """Clean up after a writer of `out` that was killed: its hidden folders, and a missing `out`.

    A ``.NAME.partial-PID`` or ``.NAME.old-PID`` of a process that is gone is removed. A kill
    between the two renames of the swap leaves no `out`: the dead writer's new folder takes its
    place if it is complete (it holds ``summary.json``), else the old one is put back.
    """
    out = Path(out)
    if not out.parent.is_dir():
        return
    dead = {"partial": [], "old": []}
    for path in out.parent.glob(f".{out.name}.*-*"):
        kind, _, pid = path.name[len(out.name) + 2 :].rpartition("-")
        if kind in dead and pid.isdigit() and not _alive(int(pid)):
            dead[kind].append(path)
    if not out.exists():
        complete = [p for p in dead["partial"] if (p / "summary.json").is_file()]
        candidates = complete + dead["old"]
        if candidates:
            os.replace(candidates[0], out)
    for path in (*dead["partial"], *dead["old"]):
        if path.exists():
            shutil.rmtree(path, ignore_errors=True)


def draw_figures(result: RunResult, folder: Path) -> list[Path]:
    """The model's figures of `result` in `folder`, with the comparison runs they ask for.

    A mechanism that defines ``companions(scenario) -> {label: Scenario}`` (consensus: the same
    scenario under the other communication laws, for Fig. 2.8) gets those scenarios simulated
    here and passed as ``companions={label: RunResult}``; mechanisms never run the runner.
    """
    mechanism = MODELS[result.scenario.model]
    tables = (result.scenario, result.topology, result.events, result.signals, result.records)
    if not hasattr(mechanism, "companions"):
        return mechanism.figures(*tables, folder)
    wanted = mechanism.companions(result.scenario)
    runs = {label: simulate(other) for label, other in wanted.items()}
    return mechanism.figures(*tables, folder, companions=runs)


def _swap_into_place(tmp: Path, out: Path) -> None:
    old = None
    if out.exists():
        old = out.parent / f".{out.name}.old-{os.getpid()}"
        os.replace(out, old)
    os.replace(tmp, out)
    if old is not None:
        shutil.rmtree(old)
