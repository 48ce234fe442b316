"""etcsim/dec/figures.py (spec 06 §9.4): which figures each scenario draws, as PNG files."""

import pyarrow.compute as pc
import pytest

from etcsim import api
from etcsim.analysis.figures import kept_figures
from tests.figure_contents import panels

_SHORT = {"dec.report.tail": 5, "dec.report.after": 0, "dec.report.rate_after": 0}

_TRACKING = ["trajectories.png", "errors.png"]


def _figures(tmp_path, scenario: str, horizon: float, **overrides) -> list:
    """The figures of shipped `scenario` cut to `horizon` s, drawn into `tmp_path`."""
    run = api.run(scenario, overrides={"horizon": horizon, **_SHORT, **overrides})
    return run.figures(tmp_path)


def _assert_pngs(paths, folder, names) -> None:
    assert [p.name for p in paths] == names
    for path in paths:
        assert path.parent == folder
        assert path.read_bytes().startswith(b"\x89PNG\r\n\x1a\n")


@pytest.mark.parametrize(
    ("scenario", "horizon", "names"),
    [
        ("dec_2d_3", 10.0, [*_TRACKING, "path_parameters.png"]),
        ("dec_3d_3", 6.0, [*_TRACKING, "path_parameters.png"]),
        ("dec_2d_1", 6.0, _TRACKING),
    ],
    ids=["2d-three", "3d-three", "2d-one"],
)
def test_dec_draws_trajectories_errors_and_with_several_trackers_gammas(
    tmp_path, scenario, horizon, names
):
    """Figs. 6.8-6.13: trajectories and errors always, gamma and gamma' only when N > 1."""
    _assert_pngs(_figures(tmp_path, scenario, horizon), tmp_path, names)


def test_dec_coordination_with_etc_draws_gammas_errors_and_the_coord_raster(tmp_path):
    """Figs. 6.16-6.17: gammas, |gamma-tilde| against h, and the raster of coord broadcasts."""
    paths = _figures(tmp_path, "dec_coordination_2d", 20.0, **{"dec.coordination.mode": "etc"})
    names = ["path_parameters.png", "gamma_errors.png", "broadcasts_coord.png"]
    _assert_pngs(paths, tmp_path, names)


def test_dec_with_etc_coordination_adds_one_raster_per_message_kind(tmp_path):
    """Fig. 6.15-6.18: the tracking figures, then gamma errors and the coord and dekf rasters."""
    paths = _figures(tmp_path, "dec_2d_3", 6.0, **{"dec.coordination.mode": "etc"})
    names = [
        *_TRACKING,
        "path_parameters.png",
        "gamma_errors.png",
        "broadcasts_coord.png",
        "broadcasts_dekf.png",
    ]
    _assert_pngs(paths, tmp_path, names)


def test_the_etc_scenario_draws_figs_6_15_to_6_18(tmp_path):
    """dec_2d_3_etc: the tracking figures, gamma-tilde against +-h, delta_k against g and the
    broadcast rasters of both kinds."""
    paths = _figures(tmp_path, "dec_2d_3_etc", 20.0)
    names = [
        *_TRACKING,
        "path_parameters.png",
        "gamma_errors.png",
        "kld.png",
        "broadcasts_coord.png",
        "broadcasts_dekf.png",
    ]
    _assert_pngs(paths, tmp_path, names)


def test_dec_figures_hold_the_runs_data(tmp_path):
    """What the ETC-coordination figures hold, read from the Figure objects: gamma and gamma'
    of each tracker on the signal grid with bar-omega, and per message kind a raster whose
    points are that kind's broadcasts of each tracker, counted in the title."""
    overrides = {"horizon": 6.0, **_SHORT, "dec.coordination.mode": "etc"}
    run = api.run("dec_2d_3", overrides=overrides)
    with kept_figures() as kept:
        run.figures(tmp_path)
    by_name = {path.name: fig for path, fig in kept.items()}
    n = 3
    grid = len(set(run.signals.column("t").to_pylist()))
    gamma, rates = panels(by_name["path_parameters.png"])
    assert gamma.labelled == {f"tracker {i}": grid for i in range(1, n + 1)}
    assert rates.legend == (*(f"tracker {i}" for i in range(1, n + 1)), "bar-omega")
    assert (gamma.ylabel, rates.ylabel, rates.xlabel) == ("gamma [rad]", "gamma' [rad/s]", "t [s]")
    sent = run.events.filter(pc.equal(run.events.column("kind"), "broadcast"))
    for kind in ("coord", "dekf"):
        mine = sent.filter(pc.equal(sent.column("msg_kind"), kind))
        (raster,) = panels(by_name[f"broadcasts_{kind}.png"])
        per_agent = [pc.sum(pc.equal(mine.column("agent"), i)).as_py() for i in range(1, n + 1)]
        assert [points for _, points in raster.lines] == per_agent
        assert raster.title == f"Broadcasts ({mine.num_rows} in all)"
        assert mine.num_rows > 0
