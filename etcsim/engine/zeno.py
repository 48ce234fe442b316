"""The projected work of an exact trigger: how many firings the run would take to its horizon.

Accumulating events are not always an accumulation point. A threshold h(t) = c0 + c1 exp(-c2 t)
with a tiny floor c0 lets the inter-event times shrink with h (the ETC bounds of spec 02 §6 are
proportional to it), so the firing rate grows like 1 / h(t) until the floor: a run with
c0 = 1e-300 and c2 = 1 1/s fires about e^(t) times per second and never reaches its horizon,
although no 100 firings ever fall within a millisecond before t = 14 s. The engine projects the
observed rate forward, scaled by the threshold's own decay, and stops such a run at once.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

__all__ = ["projected_firings"]

_NODES = 257


def projected_firings(
    rate: float,
    t: float,
    t_end: float,
    scale: Callable[[np.ndarray], np.ndarray] | None,
) -> float:
    """Firings in (t, t_end] at `rate` now, the rate growing as the threshold shrinks.

    Estimates N = rate * integral over [t, t_end] of |h(t)| / |h(s)| ds by the trapezoid rule
    on 257 nodes: inter-event times proportional to the threshold h (spec 02, the lower bounds
    of §6 are linear in c_l), the firing rate inversely proportional to it.

    Parameters
    ----------
    rate : float
        The recent firing rate, in 1/s.
    t, t_end : float
        Now and the horizon, in s.
    scale : callable or None
        The trigger's threshold h(s) on an array of times (`Trigger.scale`); None: constant.

    Returns
    -------
    float
        The projected count; inf where the threshold reaches 0 before the horizon.
    """
    if t_end <= t:
        return 0.0
    if scale is None:
        return rate * (t_end - t)
    s = np.linspace(t, t_end, _NODES)
    h = np.abs(np.broadcast_to(np.asarray(scale(s), dtype=float), s.shape))
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        growth = h[0] / h
        total = rate * float(np.sum((growth[1:] + growth[:-1]) * np.diff(s)) / 2.0)
    return total if np.isfinite(total) else np.inf
