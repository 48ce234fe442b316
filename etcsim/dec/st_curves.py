"""Spatial-temporal curves of spec 06 §2.2, (6.14)-(6.17), (6.36): the path around the target.

Tracker i follows p_d(t) = r(gamma(t)) + q(t): a closed path r(gamma) around the moving target,
travelled at the path-parameter rate gamma', with

    r(gamma) = [rx cos(gamma + g0), ry sin(gamma + g0)]                        (2-D),
    r(gamma) = [rx cos(gamma + g0), ry sin(gamma + g0), rz sin(gamma / c + g0)]  (3-D).

The phase g0 enters the vertical term undivided (spec 06 §2.2); c must not be 0 or 1, so that
the horizontal and vertical frequencies differ (3-D observability).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["StCurve"]


@dataclass(frozen=True)
class StCurve:
    """The path r(gamma) of one tracker (spec 06 (6.14), (6.36)).

    Parameters
    ----------
    radii : tuple of float
        (rx, ry) in 2-D or (rx, ry, rz) in 3-D, m, each > 0.
    phase : float
        Phase offset gamma_0, rad (2 pi (i - 1) / N spreads N trackers evenly).
    c : float
        Ratio of the horizontal to the vertical frequency (3-D only), not 0 or 1.
    """

    radii: tuple[float, ...]
    phase: float = 0.0
    c: float = 2.0

    def __post_init__(self) -> None:
        if len(self.radii) not in (2, 3) or not all(r > 0 for r in self.radii):
            raise ValueError(f"`radii` must be 2 or 3 positive numbers, found {self.radii}")
        if len(self.radii) == 3 and self.c in (0.0, 1.0):
            raise ValueError(f"`c` must not be 0 or 1 (spec 06 §2.2), found {self.c}")

    @property
    def dim(self) -> int:
        """Spatial dimension d."""
        return len(self.radii)

    def position(self, gamma: float) -> np.ndarray:
        """r(gamma), shape (d,)."""
        a = gamma + self.phase
        out = [self.radii[0] * np.cos(a), self.radii[1] * np.sin(a)]
        if self.dim == 3:
            out.append(self.radii[2] * np.sin(gamma / self.c + self.phase))
        return np.array(out)

    def tangent(self, gamma: float) -> np.ndarray:
        """r'(gamma) = dr/dgamma, shape (d,)."""
        a = gamma + self.phase
        out = [-self.radii[0] * np.sin(a), self.radii[1] * np.cos(a)]
        if self.dim == 3:
            out.append(self.radii[2] / self.c * np.cos(gamma / self.c + self.phase))
        return np.array(out)

    def desired(self, gamma: float, q: np.ndarray) -> np.ndarray:
        """p_d = r(gamma) + q (6.36), with q the target's (estimated) position."""
        return self.position(gamma) + np.asarray(q, dtype=float)
