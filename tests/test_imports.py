"""Heavy libraries load only where used (issue 14): a run without figures needs no matplotlib."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# networkx only builds generated graphs (`graph.generator`); numba loads with the first compiled
# segment and scipy.integrate with the first scipy-stepped one (an LTI run needs neither).
HEAVY = ("matplotlib", "casadi", "networkx", "numba", "scipy.integrate")

SNIPPET = """
import sys
import etcsim.cli, etcsim.mechanisms
from etcsim.runner import simulate
from etcsim.scenario import load_scenario
simulate(load_scenario({path!r}))
print(" ".join(m for m in {heavy!r} if m in sys.modules))
"""


def test_rendezvous_run_loads_no_plotting_or_casadi():
    """Loading and simulating the rendezvous scenario imports no matplotlib, CasADi, networkx,
    numba or scipy.integrate."""
    code = SNIPPET.format(path=str(ROOT / "scenarios" / "rendezvous.yaml"), heavy=HEAVY)
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT
    )
    assert out.stdout.split() == []


def test_figures_still_draw(tmp_path):
    """The lazy pyplot still gives figures (Agg backend, no screen)."""
    import numpy as np

    from etcsim.analysis.figures import kept_figures, plot_trajectories
    from tests.figure_contents import drawn

    with kept_figures() as kept:
        path = plot_trajectories(np.zeros((2, 3, 2)), tmp_path / "x.png", "t")
    (panel,) = drawn([path], kept, tmp_path)["x.png"]
    assert panel.title == "t" and panel.legend == ("agent 1", "agent 2", "agent 3")
    assert [n for _, n in panel.lines] == [2, 1, 1] * 3  # path, start, end per agent
