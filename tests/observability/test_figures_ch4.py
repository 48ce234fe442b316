"""tools/figures_ch4.py (spec 04 §9.3): the four conceptual figures and the verdicts they show."""

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

from etcsim.analysis.figures import kept_figures
from tests.figure_contents import drawn

TOOL = Path(__file__).resolve().parents[2] / "tools" / "figures_ch4.py"


@pytest.fixture(scope="module")
def figures():
    """The script, loaded as a module (tools/ is not a package), registered while in use:
    its dataclass looks its module up in `sys.modules`."""
    spec = importlib.util.spec_from_file_location("figures_ch4", TOOL)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    try:
        spec.loader.exec_module(module)
        yield module
    finally:
        del sys.modules[spec.name]


def test_main_writes_the_four_figures(figures, tmp_path, capsys):
    """Each figure draws its scenes with their verdicts in the labels (§9.3); in Fig. 4.1 the
    virtual target's ranges are the target's."""
    with kept_figures() as kept:
        assert figures.main(["--out", str(tmp_path)]) == 0
    paths = [tmp_path / f"fig4_{k}.png" for k in range(1, 5)]
    figs = drawn(paths, kept, tmp_path)
    assert "4.4 line difference" in capsys.readouterr().out

    plane, ranges = figs["fig4_1.png"]
    assert list(plane.labelled) == ["tracker p(t)", "target q(t)", "virtual target q'(t)"]
    assert (ranges.xlabel, ranges.ylabel) == ("t [s]", "range [m]")
    r, r_twin = (line.get_ydata() for line in kept[paths[0]].axes[1].lines)
    np.testing.assert_allclose(r_twin, r, rtol=1e-9)
    assert kept[paths[0]].get_suptitle().startswith("Fig. 4.1: model B unobservable")

    (fig2,) = figs["fig4_2.png"]
    assert fig2.legend == (
        "straight path: model A unobservable",
        "unicycle: model A observable",
        "target",
        "image target (straight path)",
    )
    (fig3,) = figs["fig4_3.png"]
    assert fig3.labelled == {
        f"c_x = {cx:g}: model B observable": 1001 for cx in figures.CYCLOID_DRIFTS
    }
    line, arc = figs["fig4_4.png"]
    assert line.title == "model A\ndifference: unobservable_from_difference\nstacked: unobservable"
    assert arc.title == "model A\ndifference: observable\nstacked: observable"
    assert "image target" in line.legend and "image target" not in arc.legend
    for panel in (plane, fig2, fig3, line, arc):
        assert (panel.xlabel, panel.ylabel) == ("x [m]", "y [m]")


def test_the_verdicts_the_figures_show(figures):
    """Fig. 4.1 B and the straight path A fail; unicycle, cycloids and the arc pass (§9.3)."""
    verdicts = figures.verdicts()
    assert verdicts["4.1 parallel"] == "unobservable"
    assert verdicts["4.2 line"] == "unobservable"
    assert verdicts["4.2 unicycle"] == "observable"
    for cx in figures.CYCLOID_DRIFTS:
        assert verdicts[f"4.3 cx={cx:g}"] == "observable"
    assert verdicts["4.4 line difference"] == "unobservable_from_difference"
    assert verdicts["4.4 line stacked"] == "unobservable"
    assert verdicts["4.4 arc difference"] == "observable"
    assert verdicts["4.4 arc stacked"] == "observable"


def test_the_image_targets_are_the_mirror_twins(figures):
    """q'(t) = (t, -20) in Fig. 4.1, (20, -30) in Fig. 4.2, the reflection across y = x/2 in
    Fig. 4.4; no image where the path excites."""
    np.testing.assert_allclose(figures.image("4.1 parallel"), [0.0, -20.0, 1.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(figures.image("4.2 line"), [20.0, -30.0], atol=1e-9)
    np.testing.assert_allclose(figures.image("4.4 line difference"), [36.0, -2.0], atol=1e-9)
    assert figures.image("4.2 unicycle") is None and figures.image("4.4 arc difference") is None
