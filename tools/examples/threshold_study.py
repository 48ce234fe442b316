"""How many messages does each trigger threshold cost, and how much error does it buy?

A notebook-style study with the Python API: the CPF coordination model of Mission A (thesis
Ch. 3, ideal path following), its trigger floor eta_0 = c0 swept on a log grid under two
constant delays, then messages against the final coordination error ||xi||. Run it as a
script, or cell by cell (``# %%``) in an editor or a notebook:

    python tools/examples/threshold_study.py [--points 6] [--horizon 300] [--out DIR]
"""

# %% Parameters (a notebook ignores its kernel's own arguments)
import argparse
from pathlib import Path

import etcsim

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--points", type=int, default=6, help="threshold floors per delay")
parser.add_argument("--horizon", type=float, default=300.0, help="simulated time, in s")
parser.add_argument("--out", type=Path, default=Path("runs/threshold_study"))
parser.add_argument("--workers", type=int, default=1, help="worker processes")
args, _ = parser.parse_known_args()

# %% Load the scenario and look at it
scenario = etcsim.load("cpf_delay_coordination", overrides={"horizon": args.horizon})
print(f"{scenario.name}: {scenario.description}")
print(f"threshold {scenario.params.threshold}, delay {scenario.channel.delay}")

# %% Sweep the threshold floor on two delays (every combination of the two grids)
sweep = etcsim.sweep(
    "cpf_delay_coordination",
    out=args.out,
    overrides={"horizon": args.horizon},
    grid={
        "cpf.threshold.c0": f"logspace(-3, -1, {args.points})",
        "channel.delay.value": [0.5, 2.0],
    },
    workers=args.workers,
)

# %% Messages against error, one line per point
columns = ["channel.delay.value", "cpf.threshold.c0", "broadcasts", "final_xi_norm"]
order = [("channel.delay.value", "ascending"), ("cpf.threshold.c0", "ascending")]
for row in sweep.table.sort_by(order).select(columns).to_pylist():
    print(
        f"delay {row['channel.delay.value']:4.1f} s  c0 {row['cpf.threshold.c0']:.4f}  "
        f"{row['broadcasts']:5d} broadcasts  final ||xi|| {row['final_xi_norm']:.3g} s"
    )

# %% The chart: one curve per delay
for path in sweep.plot(x="final_xi_norm", y="broadcasts", by="channel.delay.value"):
    print(path)
