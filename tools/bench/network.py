"""Network benchmark: what a TDMA medium costs the simulator (spec 07; goal: ``cpf_delay_tdma``
at most 1.3 x ``cpf_delay``'s wall time).

Each pair runs side by side, the two alternating `--repeat` times so both see the same load,
and the ratio (with / without the MAC) is that of the medians:

* Mission A: ``etcsim run`` of ``cpf_delay`` and of ``cpf_delay_tdma`` (whole processes);
* its coordination model: ``cpf_delay_coordination`` and ``cpf_delay_coordination_tdma``;
* the coordination sweep: ``etcsim sweep`` of ``cpf_delay_coordination_tdma``'s 6 slot points
  on 2 workers against 6 points of ``cpf_delay_coordination`` without a MAC (delays 0.5-3 s).

The children inherit one BLAS thread (`limit_threads`).

    python tools/bench/network.py [--repeat 3] [--workload mission_a coordination sweep]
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
SCENARIOS = ROOT / "scenarios"


def _run(name: str) -> float:
    with tempfile.TemporaryDirectory() as tmp:
        return etcsim_run(SCENARIOS / f"{name}.yaml", Path(tmp) / name)


def _sweep(name: str, *arguments: str) -> float:
    with tempfile.TemporaryDirectory() as tmp:
        command = [sys.executable, "-m", "etcsim", "sweep", str(SCENARIOS / f"{name}.yaml")]
        return timed([*command, "--workers", "2", "--out", str(Path(tmp) / name), *arguments])


# Workload -> (label, without the MAC, with it).
WORKLOADS = {
    "mission_a": (
        "Mission A, etcsim run (cpf_delay / cpf_delay_tdma)",
        lambda: _run("cpf_delay"),
        lambda: _run("cpf_delay_tdma"),
    ),
    "coordination": (
        "coordination model, 300 s, etcsim run",
        lambda: _run("cpf_delay_coordination"),
        lambda: _run("cpf_delay_coordination_tdma"),
    ),
    "sweep": (
        "coordination sweep, 6 points, 2 workers",
        lambda: _sweep("cpf_delay_coordination", "--grid", "channel.delay.value=0.5,1,1.5,2,2.5,3"),
        lambda: _sweep("cpf_delay_coordination_tdma"),
    ),
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="runs of each side (median)")
    parser.add_argument("--workload", nargs="+", choices=WORKLOADS, default=list(WORKLOADS))
    args = parser.parse_args()
    if args.repeat < 1:
        parser.error(f"--repeat must be at least 1, found {args.repeat}")
    print(f"{'workload':48s} {'no MAC s':>9s} {'TDMA s':>7s} {'ratio':>6s}")
    for name in args.workload:
        label, plain, tdma = WORKLOADS[name]
        without, with_mac = [], []
        for _ in range(args.repeat):
            without.append(plain())
            with_mac.append(tdma())
        a, b = statistics.median(without), statistics.median(with_mac)
        print(f"{label:48s} {a:9.2f} {b:7.2f} {b / a:6.2f}", flush=True)


if __name__ == "__main__":
    with limit_threads():
        main()
