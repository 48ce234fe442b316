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
    DIR/.etcsim-run              the marker: this folder is a run folder (version, format)

``estimates.parquet`` is there exactly when ``output.estimates`` is true, with only its key
columns when the model holds no estimates (continuous communication, ranging): its absence says
that estimates were not recorded, not that there were none.

Everything is written into a hidden sibling folder that is renamed into place at the end, so
an interrupted run never leaves a folder that looks complete, and a previous folder of the same
name survives until the new one is whole.

Only a run folder is ever replaced (`check_out`, before anything is simulated or written). Every
run folder carries the marker ``DIR/.etcsim-run`` (JSON: the etcsim version and the folder's
format); a folder is a run folder when every entry in it is one of the names above or the marker
(``figures/`` holding only ``.png`` files) and it holds the marker or, for folders written before
the marker, ``summary.json``. A path that does not exist, or an empty folder, is written too:
nothing is lost. Anything else is refused with a `ScenarioError`, and nothing is touched: a file,
a symbolic link, a folder holding anything else (a user's ``notes.txt``, the scenario's own
folder), the current directory or one above it, and a place that cannot be written (a file in the
way of the parent folders, a parent that is not writable). `recover` likewise renames or removes
only hidden ``.NAME.partial-PID`` / ``.NAME.old-PID`` folders that hold nothing but run-folder
names.
"""

from __future__ import annotations

import glob
import json
import os
import shutil
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from etcsim import __version__
from etcsim.errors import ScenarioError
from etcsim.mechanisms import MECHANISMS
from etcsim.runner import RunResult, simulate
from etcsim.scenario.loader import dump_scenario

__all__ = ["MARKER", "check_out", "draw_figures", "recover", "write_run", "write_table"]

MARKER = ".etcsim-run"
"""The file every run folder carries; it says the folder is etcsim's to replace."""

_FORMAT = 1
_FILES = frozenset(
    {
        MARKER,
        "scenario.resolved.yaml",
        "events.parquet",
        "signals.parquet",
        "estimates.parquet",
        "records.parquet",
        "summary.json",
    }
)


def write_run(result: RunResult, out: Path, *, plot: bool = False) -> Path:
    """Write the run folder of `result` at `out`, atomically; returns `out`.

    `out` must pass `check_out`: a new path, an empty folder or an older run folder, which is
    replaced only once the new one is whole.

    Raises
    ------
    ScenarioError
        `out` is not a place for a run folder (`check_out`); nothing was touched.
    """
    out = check_out(Path(out))
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ScenarioError(
            str(out), "", f"expected a writable place, found {_reason(exc)}"
        ) from None
    recover(out)
    tmp = out.parent / f".{out.name}.partial-{os.getpid()}"
    if os.path.lexists(tmp):
        if not _ours(tmp):
            raise ScenarioError(
                str(tmp), "", "expected no such path or a leftover of etcsim, found another"
            )
        shutil.rmtree(tmp)
    tmp.mkdir()
    try:
        marker = {"etcsim": __version__, "format": _FORMAT}
        (tmp / MARKER).write_text(json.dumps(marker) + "\n")
        (tmp / "scenario.resolved.yaml").write_text(dump_scenario(result.scenario))
        write_table(result.events, tmp / "events.parquet")
        write_table(result.signals, tmp / "signals.parquet")
        if result.scenario.output.estimates:
            write_table(result.estimates, tmp / "estimates.parquet")
        write_table(result.records, tmp / "records.parquet")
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


ROW_GROUP = 8192
"""Rows per Parquet row group: the writer holds one group's pages at a time."""


def write_table(table: pa.Table, path: Path) -> None:
    """Write `table` as Parquet in row groups of `ROW_GROUP` rows, dictionary-encoding only
    the columns that are not floats.

    A float column of a simulation rarely repeats a value, so a dictionary only costs: its hash
    table took three times the column's size while writing, and the pages fell back to plain
    encoding anyway. The 10 MB signals table of 1500 s of ``dec_2d_3`` peaked 37 MB above
    itself while written in one group with dictionaries, 8.2 MB without them, 2.2 MB in groups.
    """
    keys = [f.name for f in table.schema if not pa.types.is_floating(f.type)]
    pq.write_table(table, path, row_group_size=ROW_GROUP, use_dictionary=keys)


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
    place if it is complete (it holds ``summary.json``), else the old one is put back. Only
    folders that hold nothing but run-folder names are touched: a path of that pattern with
    anything else in it is not etcsim's and stays as it is.
    """
    out = Path(out)
    if not out.name or not out.parent.is_dir():
        return
    dead = {"partial": [], "old": []}
    for path in out.parent.glob(f".{glob.escape(out.name)}.*-*"):
        kind, _, pid = path.name[len(out.name) + 2 :].rpartition("-")
        if kind in dead and pid.isdigit() and not _alive(int(pid)) and _ours(path):
            dead[kind].append(path)
    if not os.path.lexists(out):
        complete = [p for p in dead["partial"] if (p / "summary.json").is_file()]
        candidates = complete + dead["old"]
        if candidates:
            os.replace(candidates[0], out)
    for path in (*dead["partial"], *dead["old"]):
        if path.exists():
            shutil.rmtree(path, ignore_errors=True)


def draw_figures(result: RunResult, folder: Path) -> list[Path]:
    """The model's figures of `result` in `folder`, with the comparison runs they ask for.

    A mechanism with the optional hook ``companions(scenario) -> {label: Scenario}``
    (consensus: the same scenario under the other communication laws, for Fig. 2.8) gets those
    scenarios simulated here and passed as ``companions={label: RunTables}``, the others
    ``companions=None`` (`etcsim.mechanisms.Mechanism.figures`); mechanisms never run the
    runner.

    A run with ``channel.mac`` adds ``network_timeline.png`` (spec 07 §10.3) after them.
    """
    mechanism = MECHANISMS[result.scenario.model]
    companions = None
    if hasattr(mechanism, "companions"):
        wanted = mechanism.companions(result.scenario)
        companions = {label: simulate(other).tables for label, other in wanted.items()}
    paths = mechanism.figures(result.scenario, result.tables, folder, companions=companions)
    channel = result.scenario.channel
    if channel.network:
        from etcsim.network.timeline import draw_timeline  # matplotlib, with --plot only

        window = result.scenario.output.network_window
        timeline = draw_timeline(
            result.events,
            result.topology.n,
            result.scenario.horizon,
            channel.mac,
            channel.phy,
            window,
            folder / "network_timeline.png",
        )
        paths = [*paths, timeline]
    return paths


def check_out(out: Path) -> Path:
    """Refuse `out` unless a run folder can be written there with nothing lost; returns `out`.

    Accepted: a path that does not exist (its parents can be created), an empty folder, and a
    run folder (the module docstring says how one is recognised), which the new one replaces.

    Raises
    ------
    ScenarioError
        ``error: <out>: expected ..., found ...``: a file, a symbolic link, a folder holding
        anything a run folder does not, the current directory or one above it, or a place that
        cannot be written. Nothing is touched.
    """
    out = Path(out)
    where = str(out)
    here = Path.cwd().resolve()
    target = out.resolve()
    if target == here:
        raise ScenarioError(where, "", "expected a run folder, found the current directory")
    if target in here.parents:
        raise ScenarioError(
            where, "", "expected a run folder, found a folder above the current directory"
        )
    if out.is_symlink():
        raise ScenarioError(where, "", "expected a run folder, found a symbolic link")
    if out.exists() and not out.is_dir():
        raise ScenarioError(where, "", "expected a run folder, found a file")
    if out.exists():
        found = _not_a_run_folder(out)
        if found:
            raise ScenarioError(
                where, "", f"expected a new or empty folder or an etcsim run folder, found {found}"
            )
    place = out.parent
    while not os.path.lexists(place) and place != place.parent:
        place = place.parent
    if not place.is_dir():
        raise ScenarioError(
            where, "", f"expected a writable place, found a file in the way: {place}"
        )
    if not os.access(place, os.W_OK | os.X_OK):
        raise ScenarioError(where, "", f"expected a writable place, found {place} read-only")
    return out


def _reason(exc: OSError) -> str:
    """An OSError's reason in lower case, with the path it names."""
    reason = (exc.strerror or type(exc).__name__).lower()
    return f"{reason}: {exc.filename}" if exc.filename else reason


def _strangers(folder: Path) -> list[str]:
    """The entries of `folder` that no run folder holds (``figures/`` holds PNGs alone)."""
    strangers = []
    for entry in sorted(folder.iterdir()):
        if entry.is_symlink():
            strangers.append(entry.name)
        elif entry.name == "figures" and entry.is_dir():
            strangers += [
                f"figures/{p.name}"
                for p in sorted(entry.iterdir())
                if p.is_symlink() or not p.is_file() or p.suffix != ".png"
            ]
        elif entry.name not in _FILES or not entry.is_file():
            strangers.append(entry.name)
    return strangers


def _not_a_run_folder(folder: Path) -> str:
    """What makes the existing folder `folder` no run folder to replace; empty if it is one."""
    try:
        strangers = _strangers(folder)
        names = {p.name for p in folder.iterdir()}
    except OSError as exc:
        return f"a folder that cannot be read ({_reason(exc)})"
    if strangers:
        shown = ", ".join(strangers[:3])
        more = f" and {len(strangers) - 3} more" if len(strangers) > 3 else ""
        return f"a folder holding {shown}{more}"
    if names and not names & {MARKER, "summary.json"}:
        return f"a folder without {MARKER} or summary.json"
    return ""


def _ours(path: Path) -> bool:
    """Whether the hidden `path` is a folder etcsim wrote: nothing in it but run-folder names."""
    try:
        return path.is_dir() and not path.is_symlink() and not _strangers(path)
    except OSError:
        return False


def _swap_into_place(tmp: Path, out: Path) -> None:
    old = None
    if os.path.lexists(out):
        old = out.parent / f".{out.name}.old-{os.getpid()}"
        os.replace(out, old)
    os.replace(tmp, out)
    if old is not None:
        shutil.rmtree(old)
