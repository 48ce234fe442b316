"""Memory of long runs: the peak resident memory of ``etcsim run`` against what it writes.

Runs ``scenarios/dec_2d_3.yaml`` (S2D-3) at each horizon in a fresh process that simulates and
writes the run folder (its report windows scaled with the horizon), and prints per horizon the
bytes written, the peak resident memory of that process, and the growth of the peak per byte
written beyond the shortest horizon (the goal: at most 3, the peak of the shortest run being the
constant). ``--rev`` runs a git revision too, side by side (a temporary worktree, as
``compare.py``).

    python tools/bench/memory.py [--horizons 45 450 4500] [--rev REV]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from compare import worktree

from etcsim.threads import limit_threads

ROOT = Path(__file__).resolve().parents[2]
GOAL = 3.0
"""Peak growth per byte written, at most."""


def peak_run(tree: Path, horizon: float, folder: Path) -> tuple[int, int]:
    """(bytes written, peak resident bytes) of ``etcsim run`` of S2D-3 over `horizon` on the
    package of `tree`."""
    window = horizon / 4.5  # the shipped 450 s run reports over its last 100 s
    overrides = [
        f"horizon={horizon}",
        f"dec.report.tail={window}",
        f"dec.report.after={horizon / 2}",
        f"dec.report.rate_after={window}",
    ]
    command = [sys.executable, "-m", "etcsim", "run", str(tree / "scenarios" / "dec_2d_3.yaml")]
    command += ["--out", str(folder)]
    for item in overrides:
        command += ["--set", item]
    env = dict(os.environ, PYTHONPATH=str(tree))
    child = subprocess.Popen(command, env=env, cwd=tree, stdout=subprocess.DEVNULL)
    _, status, usage = os.wait4(child.pid, 0)
    if os.waitstatus_to_exitcode(status) != 0:
        raise RuntimeError(f"{' '.join(command)} failed")
    written = sum(p.stat().st_size for p in folder.rglob("*") if p.is_file())
    return written, usage.ru_maxrss * 1024


def table(tree: Path, horizons: list[float], label: str) -> None:
    print(f"\n{label}")
    print(f"{'horizon s':>10s} {'written MB':>11s} {'peak MB':>8s} {'growth / written':>17s}")
    first = None
    with tempfile.TemporaryDirectory() as tmp:
        for k, horizon in enumerate(horizons):
            written, peak = peak_run(tree, horizon, Path(tmp) / str(k))
            first = first or (written, peak)
            growth = (peak - first[1]) / (written - first[0]) if written > first[0] else None
            ratio = "" if growth is None else f"{growth:.2f}"
            print(f"{horizon:10g} {written / 1e6:11.2f} {peak / 1e6:8.1f} {ratio:>17s}", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--horizons", type=float, nargs="+", default=[45.0, 450.0, 4500.0])
    parser.add_argument("--rev", help="also run this git revision")
    args = parser.parse_args()
    table(ROOT, args.horizons, "this checkout")
    if args.rev:
        with worktree(args.rev) as base:
            table(base, args.horizons, args.rev)
    print(f"\ngoal: growth / written <= {GOAL:g}")


if __name__ == "__main__":
    with limit_threads():
        main()
