"""The common step of the acceptance scripts: one shipped scenario over given seeds, run through
``etcsim sweep --workers``, and the run folder of each seed's point."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pyarrow.parquet as pq

ROOT = Path(__file__).resolve().parents[2]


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
