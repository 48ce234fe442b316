"""Sweep benchmark: a 24-point coordination-model CPF sweep with 1 and with 2 workers.

Eight thresholds times three delays of ``scenarios/cpf_delay_coordination.yaml`` run in fresh
sweep folders, side by side in one process: wall time of each and the speed-up. One worker runs
the points in this process; more use the spawn process pool, whose workers' start-up (imports,
numba's cached code) is counted. Both include the serial planning and the sweep charts.
Goal: >= 1.8x on 2 cores.

    python tools/bench/sweep.py [--workers 1 2] [--dask]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from etcsim import cli
from etcsim.threads import limit_threads

SCENARIO = Path(__file__).resolve().parents[2] / "scenarios" / "cpf_delay_coordination.yaml"
GRID = ["--grid", "cpf.threshold.c0=logspace(-3,-1.3,8)", "--grid", "channel.delay.value=0,2,5"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--dask", action="store_true", help="use a Dask LocalCluster instead")
    args = parser.parse_args()
    walls = {}
    for n in args.workers:
        with tempfile.TemporaryDirectory() as tmp:
            argv = ["sweep", str(SCENARIO), "--out", tmp, "--workers", str(n), *GRID]
            if args.dask:
                argv += ["--dask", "local"]
            start = time.perf_counter()
            assert cli.main(argv) == 0
            walls[n] = time.perf_counter() - start
    base = walls[args.workers[0]]
    for n, wall in walls.items():
        print(f"workers={n}: 24 points in {wall:.1f} s, speed-up {base / wall:.2f}x")


if __name__ == "__main__":
    with limit_threads():  # etcsim.threads: one BLAS thread unless the user set one
        main()
