"""etcsim/slap/figures.py (spec 05 §6): which figures each scenario draws, as PNG files."""

import pytest

from etcsim import api

_SHORT = {"slap.report.tail_start": 10, "slap.report.t_check": 10, "slap.report.encircle_start": 10}

_PNG = b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(
    ("scenario", "horizon", "names"),
    [
        ("slap_sim1_b", 30.0, ["trajectories.png", "errors.png", "distances.png"]),
        ("slap_sim2_a", 24.0, ["trajectories.png", "errors.png", "beta.png", "distances.png"]),
    ],
    ids=["sim1-b", "sim2-a"],
)
def test_slap_draws_trajectories_errors_distances_and_with_two_trackers_beta(
    tmp_path, scenario, horizon, names
):
    """Figs. 5.11 and 5.12: trajectories, errors and distances always, beta only when p = 2."""
    run = api.run(scenario, overrides={"horizon": horizon, **_SHORT})
    paths = run.figures(tmp_path)
    assert [p.name for p in paths] == names
    for path in paths:
        assert path.parent == tmp_path
        assert path.read_bytes().startswith(_PNG)
