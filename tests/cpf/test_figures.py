"""etcsim/cpf/figures.py (spec 03 §7.5): the figures of path following, and what they hold."""

import numpy as np

import etcsim
from etcsim.analysis.figures import kept_figures
from etcsim.analysis.metrics import broadcast_times
from tests.figure_contents import drawn


def test_path_following_draws_figs_3_6_to_3_9(tmp_path):
    """Model ``cpf``: Fig. 3.6 (each vehicle beside its path), 3.7 (u and r between their
    bounds), 3.8 (V_i), 3.9a (gamma_i), 3.9c (|gamma - gammahat| with a tooth per broadcast,
    against eta) and the raster; five vehicles, 5 s on the 0.2 s grid (26 points)."""
    run = etcsim.run("cpf_delay", overrides={"horizon": 5.0})
    n, k = 5, 26
    vehicles = tuple(f"vehicle {i}" for i in range(1, n + 1))
    with kept_figures() as kept:
        figs = drawn(run.figures(tmp_path), kept, tmp_path)
    assert list(figs) == [
        "trajectories.png",
        "inputs.png",
        "lyapunov.png",
        "gammas.png",
        "estimation_errors.png",
        "broadcasts.png",
    ]
    (trajectories,) = figs["trajectories.png"]
    assert (trajectories.xlabel, trajectories.ylabel) == ("y [m]", "x [m]")  # North-East
    assert trajectories.labelled == dict.fromkeys(vehicles, k)
    assert [m for _, m in trajectories.lines] == [400, k] * n  # each path, then its vehicle

    speed, turn = figs["inputs.png"]
    assert (speed.ylabel, turn.ylabel, turn.xlabel) == ("u [m/s]", "r [rad/s]", "t [s]")
    bounds = run.scenario.params.vehicles
    for panel, ax, (low, high) in zip(
        (speed, turn),
        kept[tmp_path / "inputs.png"].axes,
        ((bounds.u_min, bounds.u_max), (-bounds.r_max, bounds.r_max)),
        strict=True,
    ):
        assert panel.labelled == dict.fromkeys(vehicles, k)
        assert [line.get_ydata()[0] for line in ax.lines[n:]] == [low, high]

    for name, ylabel in (("lyapunov.png", "V_i"), ("gammas.png", "gamma_i")):
        (panel,) = figs[name]
        assert (panel.xlabel, panel.ylabel) == ("t [s]", ylabel)
        assert panel.lines == tuple((v, k) for v in vehicles) and panel.legend == vehicles

    sent = broadcast_times(run.events, n)
    errors = figs["estimation_errors.png"]
    assert [panel.ylabel for panel in errors] == list(vehicles)
    for panel, t in zip(errors, sent, strict=True):
        assert panel.lines == (("|gamma - gammahat|", k + 2 * t.size), ("eta", k))
    (raster,) = figs["broadcasts.png"]
    assert raster.title == f"Broadcasts ({sum(t.size for t in sent)} in all)"
    assert [m for _, m in raster.lines] == [t.size for t in sent]
    assert np.isclose(kept[tmp_path / "broadcasts.png"].axes[0].get_xlim()[1], 5.0)
