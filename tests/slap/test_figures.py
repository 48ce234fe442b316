"""etcsim/slap/figures.py (spec 05 §6): which figures each scenario draws, and what they hold."""

import numpy as np
import pytest

from etcsim import api
from etcsim.analysis.figures import kept_figures
from tests.figure_contents import drawn

_SHORT = {"slap.report.tail_start": 10, "slap.report.t_check": 10, "slap.report.encircle_start": 10}


@pytest.mark.parametrize(
    ("scenario", "horizon", "names", "ellipses"),
    [
        ("slap_sim1_b", 30.0, ["trajectories.png", "errors.png", "distances.png"], 4),
        ("slap_sim2_a", 24.0, ["trajectories.png", "errors.png", "beta.png", "distances.png"], 3),
    ],
    ids=["sim1-b", "sim2-a"],
)
def test_slap_draws_trajectories_errors_distances_and_with_two_trackers_beta(
    tmp_path, scenario, horizon, names, ellipses
):
    """Figs. 5.11 and 5.12: trajectories, errors and distances always, beta only when p = 2;
    one curve per tracker, target, estimate and (tracker, target) pair, sampled on the signal
    grid or once per fusion step, with an ellipse at t = 0, 10, 20, ... (spec 05 A12)."""
    run = api.run(scenario, overrides={"horizon": horizon, **_SHORT})
    params = run.scenario.params
    p, m = len(params.trackers), len(params.targets)
    k = int(np.sum(run.signals.column("agent").to_numpy() == 1))
    centre = run.records.filter(run.records.column("agent").to_numpy() == p + 1)
    fused = 1 + int(np.sum(centre.column("step").to_numpy() > 0))  # the prior, then each step
    with kept_figures() as kept:
        figs = drawn(run.figures(tmp_path), kept, tmp_path)
    assert list(figs) == names
    number = {"slap_sim1_b": "5.11", "slap_sim2_a": "5.12"}[scenario]

    (traj,) = figs["trajectories.png"]
    assert traj.title == f"Trajectories and 1-sigma ellipses (Fig. {number}a)"
    assert (traj.xlabel, traj.ylabel) == ("x [m]", "y [m]")
    for i in range(1, p + 1):
        assert traj.labelled[f"tracker p [{i}]"] == k
    for a in range(1, m + 1):
        assert traj.labelled[f"target q [{a}]"] == k
        assert traj.labelled[f"estimate q_hat [{a}]"] == fused
    assert sum(n == 100 for _, n in traj.lines) == ellipses * m
    assert {"1-sigma, t = 0 (prior)", "1-sigma, every 10 s"} <= set(traj.legend)

    errors = figs["errors.png"]
    ylabels = ["PosErr [m]", "VelErr [m/s]"] if params.target_model == "B" else ["PosErr [m]"]
    assert [panel.ylabel for panel in errors] == ylabels
    assert errors[0].title == f"Estimation errors (Fig. {number}b)"
    assert errors[-1].xlabel == "t [s]"
    assert all([n for _, n in panel.lines] == [fused] for panel in errors)

    if p == 2:
        (beta,) = figs["beta.png"]
        assert beta.ylabel == "beta [deg]"
        assert beta.lines == (*((f"beta [1,2;{a}]", k) for a in range(1, m + 1)), ("90 deg", 2))

    (dist,) = figs["distances.png"]
    assert dist.title == f"Tracker-target distances (Fig. {number}{'d' if p == 2 else 'c'})"
    pairs = tuple((f"d [{i},{a}]", k) for i in range(1, p + 1) for a in range(1, m + 1))
    assert dist.lines == (*pairs, ("r*", 2))
    assert dist.legend == tuple(label for label, _ in dist.lines)
