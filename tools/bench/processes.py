"""Whole processes for the benchmarks: the wall time of one command, of one ``etcsim run``.

A child inherits the caller's environment, so under `etcsim.threads.limit_threads` it runs one
BLAS thread too; its standard output is discarded.
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path


def timed(command: list[str]) -> float:
    """Wall time of `command` as a child process, s (it must succeed)."""
    start = time.perf_counter()
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - start


def etcsim_run(scenario: Path, folder: Path) -> float:
    """Wall time of ``etcsim run scenario --out folder`` (interpreter start, imports, scenario
    parsing, simulation, metrics and the run folder), s."""
    return timed([sys.executable, "-m", "etcsim", "run", str(scenario), "--out", str(folder)])
