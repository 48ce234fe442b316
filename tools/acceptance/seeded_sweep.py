"""What the acceptance scripts share: their entry point and its one step, a shipped scenario over
given seeds run through ``etcsim sweep --workers``.

Each script (``ranging.py``, ``slap.py``, ``dec.py``) says which scenarios it runs from which
first seed, how it reads a point's run folder and how it checks the points; `acceptance_main`
does the rest, so every script takes the same options::

    python tools/acceptance/NAME.py [--seeds 10] [--first-seed S] [--workers 2] [--out DIR]
        [--scenarios NAME ...] [--quick] [--fresh]
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TypeVar

import pyarrow.parquet as pq

ROOT = Path(__file__).resolve().parents[2]

Point = TypeVar("Point")
Line = TypeVar("Line")


def sweep_seeds(
    name: str, seeds: list[int], workers: int, out: Path, fresh: bool = False
) -> dict[int, Path]:
    """``etcsim sweep`` of ``scenarios/<name>.yaml`` over exactly `seeds` into ``out/<name>``.

    The scenario's own ``sweep:`` block (a chart's grid) is dropped, so there is one point per
    seed; with `fresh` the folder is deleted first, else points already finished are kept.

    Returns
    -------
    dict
        Seed -> the point's run folder (``summary.json``, ``signals.parquet``, ...).

    Raises
    ------
    RuntimeError
        If the sweep's points are not those of `seeds`.
    """
    folder = out / name
    if fresh and folder.exists():
        shutil.rmtree(folder)
    command = [
        sys.executable,
        "-m",
        "etcsim",
        "sweep",
        str(ROOT / "scenarios" / f"{name}.yaml"),
        "--seeds",
        f"range({seeds[0]}, {seeds[-1] + 1})",  # a lone integer would be a count of seeds
        "--workers",
        str(workers),
        "--out",
        str(folder),
        "--set",
        "sweep=null",
    ]
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL)
    table = pq.read_table(folder / "summary.parquet", columns=["point", "seed"]).to_pylist()
    found = [row["seed"] for row in table]
    if found != seeds:
        raise RuntimeError(f"{folder}: expected the points of seeds {seeds}, found {found}")
    return {row["seed"]: folder / "points" / row["point"] for row in table}


def runnable_lines(
    lines: Sequence[Line], points: dict[str, object], names: dict[str, str]
) -> tuple[list[Line], list[str]]:
    """The lines whose scenarios were all run, and what was skipped, to print after the table.

    Parameters
    ----------
    lines : sequence
        The script's lines, each with ``needs`` (scenario names), ``label`` and ``quantity``.
    points : dict
        The points by scenario, of the scenarios run.
    names : dict
        Scenario -> the spec's name, for the notes.

    Returns
    -------
    runnable : list
        The lines to check, in order.
    skipped : list of str
        The count of lines whose scenarios were none of them run, then one note per line that
        needs a scenario left out beside one that was run (a comparison).
    """
    runnable, notes, absent = [], [], 0
    for line in lines:
        missing = [names[name] for name in line.needs if name not in points]
        if len(missing) == len(line.needs):
            absent += 1
        elif missing:
            notes.append(f"{line.label}: {line.quantity} (needs {', '.join(missing)})")
        else:
            runnable.append(line)
    counted = [f"{absent} lines of the scenarios not run"] if absent else []
    return runnable, counted + notes


def acceptance_main(
    argv: list[str] | None,
    name: str,
    doc: str,
    scenarios: Sequence[str],
    *,
    first_seed: int,
    read_point: Callable[[Path, int], Point],
    check: Callable[[dict[str, dict[int, Point]]], list[str]],
) -> int:
    """The entry point of an acceptance script: sweep, read, check, and print the verdict.

    Every scenario chosen (``--scenarios``, all by default) runs over ``--seeds`` seeds from
    ``--first-seed`` (`sweep_seeds`) under ``--out`` (``runs/acceptance_<name>``); each
    point's folder is read by `read_point`, and `check` prints its tables and returns the
    failed checks, which are printed after them.

    Parameters
    ----------
    argv : list of str, optional
        The command line without the program name; None reads ``sys.argv``.
    name : str
        The script's name (``slap`` for ``slap.py``), which names the default ``--out``.
    doc : str
        The script's docstring; its first line describes the command.
    scenarios : sequence of str
        Shipped scenario names (without ``.yaml``) the script may run.
    first_seed : int
        Default of ``--first-seed``.
    read_point : callable
        ``read_point(folder, seed)``: what `check` needs of one point's run folder.
    check : callable
        ``check(points)`` with ``points[scenario][seed]`` from `read_point`, for the scenarios
        run; prints its tables and returns one line per failed check.

    Returns
    -------
    int
        The exit status: 0 when every check holds, 1 otherwise.
    """
    parser = argparse.ArgumentParser(description=doc.splitlines()[0])
    parser.add_argument("--seeds", type=int, help="number of seeds (default 10, 2 with --quick)")
    parser.add_argument(
        "--first-seed", type=int, default=first_seed, help=f"first seed (default {first_seed})"
    )
    parser.add_argument("--workers", type=int, default=2, help="sweep worker processes")
    parser.add_argument("--out", type=Path, default=ROOT / "runs" / f"acceptance_{name}")
    parser.add_argument(
        "--scenarios",
        nargs="+",
        choices=scenarios,
        default=list(scenarios),
        help="a subset of the scenarios (a comparison needing one left out is skipped)",
    )
    parser.add_argument("--quick", action="store_true", help="2 seeds: a smoke test")
    parser.add_argument(
        "--fresh", action="store_true", help="delete the scenarios' sweep folders under --out"
    )
    args = parser.parse_args(argv)
    count = args.seeds if args.seeds is not None else 2 if args.quick else 10
    if count < 1:
        parser.error(f"--seeds must be at least 1, found {count}")
    seeds = list(range(args.first_seed, args.first_seed + count))
    points = {
        scenario: {
            seed: read_point(folder, seed)
            for seed, folder in sweep_seeds(
                scenario, seeds, args.workers, args.out, args.fresh
            ).items()
        }
        for scenario in args.scenarios
    }
    failures = check(points)
    print()
    for line in failures:
        print(f"FAIL {line}")
    print("all checks hold" if not failures else f"{len(failures)} checks failed")
    return 1 if failures else 0
