"""Regenerate a golden regression file: python tools/regen_golden.py NAME

NAME is a shipped scenario; the file records its first 10 broadcast instants per agent under
tests/golden/NAME_first_events.json. Only run this after a deliberate change of behaviour.
"""

import json
import sys
from pathlib import Path

from etcsim.analysis.metrics import broadcast_times
from etcsim.runner import simulate
from etcsim.scenario import load_scenario

ROOT = Path(__file__).resolve().parent.parent
FIRST = 10


def main(name: str) -> None:
    run = simulate(load_scenario(ROOT / "scenarios" / f"{name}.yaml"))
    times = broadcast_times(run.events, run.topology.n)
    first = {str(i + 1): t[:FIRST].tolist() for i, t in enumerate(times)}
    out = ROOT / "tests" / "golden" / f"{name}_first_events.json"
    payload = {"scenario": name, "first_events": first}
    out.write_text(json.dumps(payload, indent=1) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main(sys.argv[1])
