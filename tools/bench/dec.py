"""DEC benchmark: wall time of ``etcsim run`` on S2D-3, S3D-3, E2D-3 and E3D-3 (spec 06).

Each scenario runs as a whole ``etcsim run`` process (interpreter start, imports, scenario
parsing, simulation, metrics and the run folder, written to a temporary folder), `--repeat`
times in turn; prints the median and least wall time beside the goal (20 s each with periodic
communication, 10 s each event-triggered), and the ratio median / goal (below 1 meets it).
``--acceptance`` also times the whole Chapter 6 acceptance on 2 workers (goal 25 minutes). The
children inherit one BLAS thread (`limit_threads`).

    python tools/bench/dec.py [--repeat 3] [--scenario dec_2d_3 ...] [--acceptance]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
from pathlib import Path

from processes import etcsim_run, timed

from etcsim.threads import limit_threads

ROOT = Path(__file__).resolve().parents[2]

# Scenario -> (label, goal wall time in s).
WORKLOADS = {
    "dec_2d_3": ("dec_2d_3 (S2D-3), 450 s, 3 trackers, periodic DEKF", 20.0),
    "dec_3d_3": ("dec_3d_3 (S3D-3), 200 s, 3 trackers, periodic DEKF", 20.0),
    "dec_2d_3_etc": ("dec_2d_3_etc (E2D-3), 450 s, KLD-triggered DEKF", 10.0),
    "dec_3d_3_etc": ("dec_3d_3_etc (E3D-3), 200 s, KLD-triggered DEKF", 10.0),
}

ACCEPTANCE_GOAL = 25 * 60.0
"""The whole of tools/acceptance/dec.py on 2 workers, s."""


def _wall(name: str) -> float:
    """Wall time of one ``etcsim run`` process of scenario `name`, s."""
    with tempfile.TemporaryDirectory() as tmp:
        return etcsim_run(ROOT / "scenarios" / f"{name}.yaml", Path(tmp) / name)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="runs per scenario (median)")
    parser.add_argument("--scenario", nargs="+", choices=WORKLOADS, default=list(WORKLOADS))
    parser.add_argument(
        "--acceptance",
        action="store_true",
        help="also time the whole tools/acceptance/dec.py on 2 workers (a fresh folder)",
    )
    args = parser.parse_args()
    if args.repeat < 1:
        parser.error(f"--repeat must be at least 1, found {args.repeat}")
    print(f"{'run':52s} {'runs':>5s} {'median s':>9s} {'min s':>7s} {'goal s':>7s} {'ratio':>6s}")
    for name in args.scenario:
        label, goal = WORKLOADS[name]
        walls = [_wall(name) for _ in range(args.repeat)]
        median = statistics.median(walls)
        print(
            f"{label:52s} {len(walls):5d} {median:9.2f} {min(walls):7.2f} {goal:7.1f} "
            f"{median / goal:6.2f}"
        )
    if args.acceptance:
        with tempfile.TemporaryDirectory() as tmp:
            tool = ROOT / "tools" / "acceptance" / "dec.py"
            wall = timed([sys.executable, str(tool), "--workers", "2", "--out", tmp])
        label = "tools/acceptance/dec.py, 2 workers"
        goal = ACCEPTANCE_GOAL
        print(f"{label:52s} {1:5d} {wall:9.2f} {wall:7.2f} {goal:7.1f} {wall / goal:6.2f}")


if __name__ == "__main__":
    with limit_threads():  # etcsim.threads: one BLAS thread unless the user set one
        main()
