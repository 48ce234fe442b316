"""Spatial-temporal curves of spec 06 §2.2, (6.14)-(6.17), (6.36): the path around the target.

Tracker i follows p_d(t) = r(gamma(t)) + q(t): a closed path r(gamma) around the moving target,
travelled at the path-parameter rate gamma', with

    r(gamma) = [rx cos(gamma + g0), ry sin(gamma + g0)]                        (2-D),
    r(gamma) = [rx cos(gamma + g0), ry sin(gamma + g0), rz sin(gamma / c + g0)]  (3-D).

The phase g0 enters the vertical term undivided (spec 06 §2.2); c must not be 0 or 1, so that
the horizontal and vertical frequencies differ (3-D observability).
"""

from __future__ import annotations

import math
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

    def _terms(self, gamma, cos, sin) -> tuple[list, list]:
        """r(gamma) and r'(gamma) as lists of components, with the given cos and sin."""
        a = gamma + self.phase
        ca, sa = cos(a), sin(a)
        r = [self.radii[0] * ca, self.radii[1] * sa]
        dr = [-self.radii[0] * sa, self.radii[1] * ca]
        if self.dim == 3:
            b = gamma / self.c + self.phase
            r.append(self.radii[2] * sin(b))
            dr.append(self.radii[2] / self.c * cos(b))
        return r, dr

    def position(self, gamma) -> np.ndarray:
        """r(gamma), shape (d,) or (d, k) for gamma of shape () or (k,)."""
        return np.array(self._terms(gamma, np.cos, np.sin)[0])

    def tangent(self, gamma) -> np.ndarray:
        """r'(gamma) = dr/dgamma, shape (d,) or (d, k)."""
        return np.array(self._terms(gamma, np.cos, np.sin)[1])

    def frame(self, gamma: float) -> tuple[list[float], list[float]]:
        """(r(gamma), r'(gamma)) of one scalar gamma as lists of floats (the fast path of the
        trackers' right-hand side)."""
        return self._terms(float(gamma), math.cos, math.sin)
