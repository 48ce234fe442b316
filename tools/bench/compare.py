"""Side-by-side cost of a change: the same workloads on this checkout and on a git revision.

The revision is checked out into a temporary git worktree; each workload runs in a fresh
process per tree, the two trees alternating, so both see the same machine load. Prints the
least CPU time of each (the run least disturbed by other load), their ratio (this checkout /
revision), and the median of the ratios of the runs taken in pairs.

    python tools/bench/compare.py [--rev HEAD] [--repeat 5] [--workload six_agents engine_1000]
"""

from __future__ import annotations

import argparse
import contextlib
import os
import statistics
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path

from etcsim.threads import limit_threads

ROOT = Path(__file__).resolve().parents[2]

# Each workload is a Python snippet run with the tree's package first on sys.path; it prints
# the CPU seconds of the simulation alone (imports and scenario parsing excluded): with one BLAS
# thread that is its wall time, less the time another process took the core.
WORKLOADS = {
    "six_agents": (
        "consensus_six_agents, ETC-A, 10 s (nonlinear, RK45)",
        """
import time
from etcsim.runner import simulate
from etcsim.scenario import load_scenario
sc = load_scenario("{root}/scenarios/consensus_six_agents.yaml", [])
t = time.process_time(); simulate(sc); print(time.process_time() - t)
""",
    ),
    "six_agents_etc_b": (
        "consensus_six_agents_etc_b, 10 s (nonlinear, RK45)",
        """
import time
from etcsim.runner import simulate
from etcsim.scenario import load_scenario
sc = load_scenario("{root}/scenarios/consensus_six_agents_etc_b.yaml", [])
t = time.process_time(); simulate(sc); print(time.process_time() - t)
""",
    ),
    "engine_1000": (
        "tools/bench/engine.py network, N = 1000, 10 s (exact LTI)",
        """
import sys, time
sys.path.insert(0, "{bench}")
from engine import network, run_etcsim
adj, x0 = network(1000, seed=1000)
t = time.process_time(); run_etcsim(adj, x0, 10.0); print(time.process_time() - t)
""",
    ),
    "coordination": (
        "cpf_delay_coordination, 300 s (nonlinear, RK45)",
        """
import time
from etcsim.runner import simulate
from etcsim.scenario import load_scenario
sc = load_scenario("{root}/scenarios/cpf_delay_coordination.yaml", [])
t = time.process_time(); simulate(sc); print(time.process_time() - t)
""",
    ),
}


@contextlib.contextmanager
def worktree(rev: str) -> Iterator[Path]:
    """A temporary detached git worktree of `rev`, removed on exit."""
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(tmp) / "base"
        subprocess.run(
            ["git", "-C", str(ROOT), "worktree", "add", "--detach", str(base), rev],
            check=True,
            capture_output=True,
        )
        try:
            yield base
        finally:
            subprocess.run(
                ["git", "-C", str(ROOT), "worktree", "remove", "--force", str(base)], check=True
            )


def _time(tree: Path, snippet: str) -> float:
    code = snippet.format(root=ROOT, bench=ROOT / "tools" / "bench")
    env = dict(os.environ, PYTHONPATH=str(tree))  # one BLAS thread: limit_threads, below
    # cwd = the tree: `python -c` puts the working directory first on sys.path, before
    # PYTHONPATH and before the editable install's finder.
    out = subprocess.run(
        [
            sys.executable,
            "-c",
            f"import etcsim; assert etcsim.__file__.startswith({str(tree)!r})\n{code}",
        ],
        env=env,
        cwd=tree,
        check=True,
        capture_output=True,
        text=True,
    )
    return float(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rev", default="HEAD", help="git revision to compare against")
    parser.add_argument("--repeat", type=int, default=5, help="runs per tree and workload")
    parser.add_argument("--workload", nargs="+", choices=WORKLOADS, default=list(WORKLOADS))
    args = parser.parse_args()
    with worktree(args.rev) as base:
        print(
            f"{'workload':58s} {'this s':>8s} {args.rev[:10]:>10s} {'ratio':>6s} {'pairwise':>9s}"
        )
        for name in args.workload:
            label, snippet = WORKLOADS[name]
            mine, theirs = [], []
            for _ in range(args.repeat):
                mine.append(_time(ROOT, snippet))
                theirs.append(_time(base, snippet))
            a, b = min(mine), min(theirs)
            ratio = statistics.median(m / t for m, t in zip(mine, theirs, strict=True))
            print(f"{label:58s} {a:8.3f} {b:10.3f} {a / b:6.3f} {ratio:9.3f}")


if __name__ == "__main__":
    with limit_threads():  # etcsim.threads: one BLAS thread unless the user set one
        main()
