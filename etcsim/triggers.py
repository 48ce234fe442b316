"""Threshold functions h(t) and the state-error trigger, pure numpy, testable without simpy.

A trigger function follows the engine's sign convention: ``g < 0`` is quiet, ``g >= 0`` fires.
Every function here accepts scalar or array times, so one implementation serves both exact
crossing location along a dense solution and sampled monitoring.
"""

from __future__ import annotations

from typing import Annotated, Literal

import numpy as np

from etcsim.config import Tag, config, param

__all__ = ["ConstantThreshold", "ExpDecayThreshold", "Threshold", "state_error"]


@config
class ConstantThreshold:
    """Constant threshold h(t) = value (thesis (1.5)); YAML ``{kind: constant, value: ..}``."""

    kind: Literal["constant"] = param("constant", doc="threshold family: constant")
    value: float = param(doc="threshold h, in state units", gt=0.0)

    def __call__(self, t: float | np.ndarray) -> np.ndarray:
        """Evaluate h at time(s) `t`."""
        return self.value if np.ndim(t) == 0 else np.full(np.shape(t), self.value)

    @property
    def lower(self) -> float:
        """The floor c_l = inf_t h(t)."""
        return self.value

    @property
    def upper(self) -> float:
        """The ceiling c_u = sup_t h(t)."""
        return self.value


@config
class ExpDecayThreshold:
    """Threshold h(t) = c0 + c1 exp(-c2 t) (thesis §2.7); YAML ``{kind: exp_decay, c0, c1, c2}``.

    Time is absolute, from t0 = 0 (spec 02, A4). Zeno exclusion needs c_l > 0, so ``c0 > 0``
    is required.
    """

    kind: Literal["exp_decay"] = param("exp_decay", doc="threshold family: exponential decay")
    c0: float = param(doc="floor c0 of the threshold", gt=0.0)
    c1: float = param(0.0, doc="initial excess c1 over the floor", ge=0.0)
    c2: float = param(0.0, doc="decay rate c2, in 1/s", ge=0.0)

    def __call__(self, t: float | np.ndarray) -> np.ndarray:
        """Evaluate h at time(s) `t`."""
        return self.c0 + self.c1 * np.exp(-self.c2 * np.asarray(t, dtype=float))

    @property
    def lower(self) -> float:
        """The floor c_l: c0 when the excess decays, c0 + c1 when c2 = 0."""
        return self.c0 if self.c2 > 0 else self.c0 + self.c1

    @property
    def upper(self) -> float:
        """The ceiling c_u = c0 + c1."""
        return self.c0 + self.c1


Threshold = Annotated[ConstantThreshold | ExpDecayThreshold, Tag("kind")]


def state_error(x: np.ndarray, x_hat: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Trigger (2.29): delta_i = ||x_i - xhat_i|| - h_i(t).

    Parameters
    ----------
    x, x_hat : ndarray, shape (n,) or (n, k)
        True state and replica; columns are time samples.
    h : ndarray, shape () or (k,)
        Threshold values at the same times.

    Returns
    -------
    ndarray, shape () or (k,)
        Negative while quiet; the agent broadcasts when it reaches zero.
    """
    # NOTE: sqrt of a sum instead of np.linalg.norm: this runs at every root-finding step.
    d = np.asarray(x) - np.asarray(x_hat)
    return np.sqrt(np.einsum("i...,i...->...", d, d)) - h
