"""etcsim/dec/figures.py (spec 06 §9.4): which figures each scenario draws, as PNG files."""

import pytest

from etcsim import api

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
