"""Range-dependent loss (spec 07 §7.1): a loss probability piecewise linear in distance.

Each reception is lost with probability ``P(d)``, ``d`` the sender-receiver distance, linear
between the rows ``(r_k, P_k)`` of a table and clamped outside it: ``P(d) = P_1`` for
``d <= r_1`` and ``P_n`` for ``d >= r_n``.

The preset `MISSION2012` is the isotonic (non-decreasing) least-squares fit, by pool adjacent
violators, of the 20 directed links of the Mission 2012 table (Chitre et al., OCEANS'13),
both directions of each link averaged first.
"""

from __future__ import annotations

from collections.abc import Sequence
from types import MappingProxyType
from typing import Literal

import numpy as np

from etcsim.config import config, param

__all__ = ["MISSION2012", "PRESETS", "RangeTableLoss", "check_rows", "loss_probability"]

MISSION2012: tuple[tuple[float, float], ...] = (
    (281.0, 0.069),
    (303.0, 0.069),
    (366.0, 0.1545),
    (412.0, 0.1705),
    (577.0, 0.3995),
    (609.0, 1.6225 / 3.0),  # the pooled mean of the links at 609, 630 and 661 m
    (630.0, 1.6225 / 3.0),
    (661.0, 1.6225 / 3.0),
    (876.0, 0.85775),
    (921.0, 0.85775),
)
"""Preset ``mission2012``: rows (range in m, loss probability) of spec 07 §7.1."""

PRESETS = MappingProxyType({"mission2012": MISSION2012})
"""The shipped tables by preset name."""


def loss_probability(d: float, rows: Sequence[tuple[float, float]]) -> float:
    """Loss probability ``P(d)`` at distance `d` (spec 07 §7.1): linear in rows, clamped.

    Parameters
    ----------
    d : float
        Sender-receiver distance, in m.
    rows : sequence of (float, float)
        ``(range, probability)`` rows, ranges strictly increasing (`check_rows`).
    """
    ranges = [r for r, _ in rows]
    probabilities = [p for _, p in rows]
    return float(np.interp(d, ranges, probabilities))


def check_rows(rows: Sequence[tuple[float, float]]) -> list[tuple[str, str]]:
    """Problems of a table (spec 07 §13) as ``(key, message)`` pairs, keys ``<row index>``.

    At least one row; ranges >= 0 and strictly increasing; probabilities in [0, 1].

    Parameters
    ----------
    rows : sequence of (float, float)
        ``(range, probability)`` rows.
    """
    if not rows:
        return [("", "expected at least one row [range, probability], found none")]
    previous = None
    for k, (r, p) in enumerate(rows):
        if not r >= 0.0:
            return [(f"{k}.0", f"expected a range >= 0, found {r:g} (row {k + 1})")]
        if previous is not None and not r > previous:
            return [
                (
                    f"{k}.0",
                    f"expected strictly increasing ranges, found {r:g} after "
                    f"{previous:g} (row {k + 1})",
                )
            ]
        if not 0.0 <= p <= 1.0:
            return [(f"{k}.1", f"expected a probability in [0, 1], found {p:g} (row {k + 1})")]
        previous = r
    return []


@config
class RangeTableLoss:
    """Loss model ``range_table`` (spec 07 §7.1): each reception lost with probability P(d).

    Exactly one of ``table`` and ``preset``. One uniform draw per reception from the link's
    stream; ``d`` is the distance at the on-air start (at the send instant without a MAC).
    """

    model: Literal["range_table"] = param("range_table", doc="loss model: range-dependent")
    table: tuple[tuple[float, float], ...] | None = param(
        None, doc="rows [range in m, loss probability], ranges strictly increasing"
    )
    preset: Literal["mission2012"] | None = param(
        None, doc="a shipped table instead of rows: mission2012 (Chitre et al., OCEANS'13)"
    )

    def check(self) -> list[tuple[str, str]]:
        """Cross-field checks: exactly one of ``table`` and ``preset``; the rows' rules."""
        if (self.table is None) == (self.preset is None):
            found = "both" if self.table is not None else "neither"
            return [("", f"expected exactly one of table, preset, found {found}")]
        if self.table is None:
            return []
        return [
            (f"table.{key}" if key else "table", message) for key, message in check_rows(self.table)
        ]

    @property
    def rows(self) -> tuple[tuple[float, float], ...]:
        """The table's rows, the preset's if one is named."""
        return PRESETS[self.preset] if self.preset is not None else self.table

    def probability(self, distance: float) -> float:
        """Loss probability at `distance` metres.

        Parameters
        ----------
        distance : float
            Sender-receiver distance, in m.
        """
        return loss_probability(distance, self.rows)
