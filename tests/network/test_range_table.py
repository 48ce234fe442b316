"""Range-dependent loss (spec 07 §7.1): the Mission 2012 preset, interpolation, checks."""

import numpy as np
import pytest

from etcsim.errors import ScenarioError
from etcsim.network.range_table import MISSION2012, RangeTableLoss, check_rows, loss_probability
from etcsim.scenario.typed import build

# The measured (a->b, b->a) loss of the ten links of §7.1's table, by range.
MEASURED = {
    281: (0.197, 0.038),
    303: (0.023, 0.018),
    366: (0.239, 0.070),
    412: (0.157, 0.184),
    577: (0.639, 0.160),
    609: (0.900, 0.871),
    630: (0.435, 0.070),
    661: (0.643, 0.326),
    876: (0.975, 0.760),
    921: (0.870, 0.826),
}


def _isotonic(values):
    """Pool adjacent violators: the non-decreasing least-squares fit of equal weights."""
    blocks = []
    for v in values:
        blocks.append([v, 1])
        while len(blocks) > 1 and blocks[-2][0] > blocks[-1][0]:
            (v2, n2), (v1, n1) = blocks.pop(), blocks.pop()
            blocks.append([(v1 * n1 + v2 * n2) / (n1 + n2), n1 + n2])
    return [v for v, n in blocks for _ in range(n)]


def test_the_preset_is_the_isotonic_fit_of_the_measured_links():
    """§7.1: the preset rows are PAVA of the direction-averaged measurements."""
    fit = _isotonic([(a + b) / 2 for a, b in MEASURED.values()])
    assert [r for r, _ in MISSION2012] == list(MEASURED)
    assert [p for _, p in MISSION2012] == pytest.approx(fit, abs=1e-12)
    assert [p for _, p in MISSION2012] == pytest.approx(
        [0.069, 0.069, 0.1545, 0.1705, 0.3995, 0.540833, 0.540833, 0.540833, 0.85775, 0.85775],
        abs=5e-7,
    )


def test_net_rt_1_interpolated_and_clamped_values():
    """NET-RT-1: P(100) = 0.069, P(500) = 0.292633, P(700) = 0.598321, P(2000) = 0.85775.

    The spec prints P(700) = 0.598318; the linear interpolation of its own rows is
    0.540833 + (0.85775 - 0.540833) * 39/215 = 0.5983205 (0.5983198 with the rounded row).
    """
    assert loss_probability(100.0, MISSION2012) == pytest.approx(0.069, abs=1e-12)
    assert loss_probability(500.0, MISSION2012) == pytest.approx(0.292633, abs=5e-7)
    assert loss_probability(700.0, MISSION2012) == pytest.approx(0.598321, abs=5e-7)
    assert loss_probability(2000.0, MISSION2012) == pytest.approx(0.85775, abs=1e-12)


def test_net_rt_2_monte_carlo_losses_over_a_500_m_link():
    """NET-RT-2: 20 000 draws lose a fraction within 0.292633 +- 0.016 (5 sigma)."""
    p = loss_probability(500.0, MISSION2012)
    lost = np.random.default_rng(2012).random(20_000) < p
    assert abs(lost.mean() - 0.292633) <= 0.016


def test_a_single_row_is_a_constant():
    assert loss_probability(5.0, [(100.0, 0.2)]) == loss_probability(500.0, [(100.0, 0.2)]) == 0.2


def test_the_loss_model_reads_a_table_or_a_preset():
    preset = build(RangeTableLoss, {"model": "range_table", "preset": "mission2012"}, "f")
    assert preset.rows == MISSION2012
    assert preset.probability(500.0) == loss_probability(500.0, MISSION2012)
    table = build(RangeTableLoss, {"table": [[0, 0.0], [100, 1.0]]}, "f")
    assert table.probability(25.0) == pytest.approx(0.25)


@pytest.mark.parametrize(
    ("data", "match"),
    [
        ({}, r"channel\.loss: expected exactly one of table, preset, found neither$"),
        ({"table": [[1, 0.1]], "preset": "mission2012"}, "found both$"),
        ({"table": []}, r"channel\.loss\.table: expected at least one row"),
        (
            {"table": [[281, 0.1], [303, 0.1], [366, 0.1], [577, 0.2], [412, 0.3]]},
            r"channel\.loss\.table\.4\.0: expected strictly increasing ranges, found 412 after "
            r"577 \(row 5\)$",
        ),
        ({"table": [[-1, 0.1]]}, r"table\.0\.0: expected a range >= 0, found -1 \(row 1\)$"),
        ({"table": [[1, 1.2]]}, r"table\.0\.1: expected a probability in \[0, 1\], found 1.2"),
        ({"preset": "mission2013"}, r"channel\.loss\.preset: expected one of 'mission2012'"),
    ],
)
def test_bad_tables_are_refused_with_one_line(data, match):
    with pytest.raises(ScenarioError, match=match):
        build(RangeTableLoss, {"model": "range_table", **data}, "f.yaml", "channel.loss")


def test_check_rows_accepts_the_preset():
    assert check_rows(MISSION2012) == []
