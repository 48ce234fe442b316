"""The targets of spec 05 §2.2 and §6.1: point masses drifting in the field u(q), in closed form.

Every target of the simulations follows q' = u(q) = [a + b cos(k x), a + b sin(k x)] (Table 5.1:
a = 0.2 m/s, b = 0.1 m/s, k = 0.1 1/m), which depends on the target's own x only. The x equation
phi' = k (a + b cos phi), phi = k x, separates: with w = k sqrt(a^2 - b^2) and
c = sqrt((a + b) / (a - b)),

    tan(phi / 2) = c tan(psi),   psi = psi_0 + w t / 2,

and then y' = a + b sin phi integrates to y = y_0 + a t - ln((a + b cos phi) / (a + b cos phi_0))
/ k. So the truth is exact at any instant, where spec 05 §2.2 integrates the field by RK4 at a
step of at most 0.1 s (the closed form is the limit of that integration; a test checks it
against an adaptive solver to 1e-9 m over 400 s).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["DriftingTarget"]


def _half_angle(theta: np.ndarray, ratio: float) -> np.ndarray:
    """The continuous branch of atan(ratio tan(theta)), equal to theta at multiples of pi."""
    return np.arctan2(ratio * np.sin(theta), np.cos(theta)) + 2 * np.pi * np.round(
        theta / (2 * np.pi)
    )


@dataclass(frozen=True)
class DriftingTarget:
    """A target in the field u(q) = [a + b cos(k x), a + b sin(k x)] from `start` at t = 0.

    Parameters
    ----------
    start : tuple of float
        q(0) = (x0, y0), m.
    a, b : float
        Field constants, m/s, with a > |b| (the speed never vanishes).
    k : float
        Spatial frequency, 1/m, nonzero.
    """

    start: tuple[float, float]
    a: float = 0.2
    b: float = 0.1
    k: float = 0.1

    def __post_init__(self) -> None:
        if not self.a > abs(self.b) or self.k == 0.0:
            raise ValueError(
                f"expected a > |b| and k != 0, found a={self.a}, b={self.b}, k={self.k}"
            )

    @property
    def dim(self) -> int:
        """The plane."""
        return 2

    def _phase(self, t: np.ndarray) -> np.ndarray:
        """phi(t) = k x(t)."""
        a, b, k = self.a, self.b, self.k
        c = np.sqrt((a + b) / (a - b))
        w = k * np.sqrt(a * a - b * b)
        psi0 = _half_angle(np.asarray(k * self.start[0] / 2), 1.0 / c)
        return 2 * _half_angle(psi0 + w * t / 2, c)

    def position(self, t: float | np.ndarray) -> np.ndarray:
        """q(t), shape (2,) or (k, 2)."""
        t = np.asarray(t, dtype=float)
        phi = self._phase(t)
        a, b, k = self.a, self.b, self.k
        phi0 = k * self.start[0]
        y = self.start[1] + a * t - np.log((a + b * np.cos(phi)) / (a + b * np.cos(phi0))) / k
        return np.stack([phi / k, y], axis=-1)

    def velocity(self, t: float | np.ndarray) -> np.ndarray:
        """q'(t) = u(q(t)), shape (2,) or (k, 2)."""
        phi = self._phase(np.asarray(t, dtype=float))
        return np.stack([self.a + self.b * np.cos(phi), self.a + self.b * np.sin(phi)], axis=-1)
