"""An etcsim plug-in of channel models: ``delay: {model: pareto}``, ``loss: {model: every_nth}``.

Installed, it registers `ParetoDelay` under the entry-point group ``etcsim.delays`` and
`EveryNthLoss` under ``etcsim.losses`` (see ``pyproject.toml``). Each is a configuration class
whose ``model`` field is its entry point's name; etcsim validates its fields like those of the
built-in models and draws from the link's own generator.
"""

from typing import Literal

import numpy as np

from etcsim.config import config, param

__all__ = ["EveryNthLoss", "ParetoDelay"]


@config
class ParetoDelay:
    """Heavy-tailed delay: scale * (1 + Lomax(alpha)), Pareto with minimum `scale` seconds.

    P(delay > d) = (scale / d) ** alpha for d >= scale; the mean is finite for alpha > 1.
    """

    model: Literal["pareto"] = param("pareto", doc="delay model: Pareto")
    scale: float = param(doc="smallest delay, in s", gt=0.0)
    alpha: float = param(2.5, doc="tail index", gt=0.0)

    def sample(self, rng: np.random.Generator, distance: float) -> float:
        """Draw one delay in seconds."""
        return self.scale * (1.0 + float(rng.pareto(self.alpha)))


@config
class EveryNthLoss:
    """Every `n`-th transmission on each link is lost (the n-th, the 2n-th, ...)."""

    model: Literal["every_nth"] = param("every_nth", doc="loss model: periodic losses")
    n: int = param(doc="period of the losses, in transmissions", ge=1)

    def lost(self, rng: np.random.Generator, t: float, state: list) -> bool:
        """Whether this transmission is lost; `state` holds the link's count so far."""
        count = (state[0] if state else 0) + 1
        state[:] = [count]
        return count % self.n == 0
