"""An etcsim plug-in: event-triggered consensus of double integrators, ``model: double_integrator``.

Installed, it registers `DOUBLE_INTEGRATOR` under the entry-point group ``etcsim.mechanisms``
(see ``pyproject.toml``), and etcsim finds it by that name.
"""

from etcsim_double_integrator.agent import DoubleIntegratorAgent, free_motion
from etcsim_double_integrator.mechanism import (
    DOUBLE_INTEGRATOR,
    DoubleIntegratorParams,
    RelativeThreshold,
    closed_loop_poles,
)

__all__ = [
    "DOUBLE_INTEGRATOR",
    "DoubleIntegratorAgent",
    "DoubleIntegratorParams",
    "RelativeThreshold",
    "closed_loop_poles",
    "free_motion",
]
