"""Engine settings read from the scenario: numerical tolerances and trigger monitoring."""

from __future__ import annotations

from typing import Literal

from etcsim.config import config, param

__all__ = ["MAX_SCAN_WINDOWS", "MonitoringSpec", "SolverSpec"]

MAX_SCAN_WINDOWS = 1e6
"""Most windows of one segment's trigger scan on an exact LTI segment (the loader refuses a
``solver.lti_scan_step`` that needs more): each window costs a column of (n + 1) complex
numbers, so 1e6 windows of a 10-state agent take about 180 MB."""


@config
class SolverSpec:
    """Numerical settings of the segment propagators and of the engine's time guards."""

    rtol: float = param(1e-9, doc="relative tolerance of nonlinear (ODE) segments", gt=0.0)
    atol: float = param(1e-11, doc="absolute tolerance of nonlinear (ODE) segments", gt=0.0)
    method: Literal["RK45", "DOP853", "Radau", "BDF", "LSODA", "RK23"] = param(
        "RK45", doc="scipy.integrate solver of nonlinear segments"
    )
    compiled: bool = param(
        True,
        doc="step RK45 segments in compiled code where the model offers a compiled right-hand "
        "side (numba); false: scipy's RK45",
    )
    max_step: float | None = param(
        None, doc="longest solver step of nonlinear segments, in s (none: no limit)", gt=0.0
    )
    lookahead: float = param(1.0, doc="longest segment before the agent re-plans, in s", gt=0.0)
    lti_scan_step: float = param(
        0.01,
        doc="longest window of the trigger scan on exact LTI segments (four at least, 1e6 at "
        "most per segment), in s",
        gt=0.0,
    )
    trigger_tol: float = param(
        1e-9,
        doc="a trigger with g >= -trigger_tol x its threshold's size at a restart instant "
        "fires (x 1 without a threshold)",
        ge=0.0,
    )
    invariant_tol: float = param(
        1e-6,
        doc="an exact trigger above this fraction of its threshold without firing is a violation",
        ge=0.0,
    )
    time_tol: float = param(
        1e-12, doc="scheduling this far into the past is clamped to now, further raises", ge=0.0
    )
    zeno_max_refires: int = param(
        10, doc="firings of one trigger at one instant before the run stops (Zeno)", ge=1
    )
    zeno_window: float = param(1e-9, doc="firings closer than this count as one instant, s", ge=0.0)
    zeno_burst: int = param(
        100, doc="firings of one exact trigger within zeno_burst_window that stop the run", ge=2
    )
    zeno_burst_window: float = param(
        1e-3, doc="window of simulated time for accumulating firings (Zeno), in s", gt=0.0
    )
    max_ticks: float = param(
        1e7,
        doc="most instants of any periodic grid (ticks, sampling), segments of one agent, and "
        "firings of one exact trigger projected from its recent rate, over the horizon",
        gt=0.0,
    )


@config
class MonitoringSpec:
    """How triggers are monitored: exactly (M1) or every Ts seconds (M2, spec 02 §4.6)."""

    mode: Literal["exact", "sampled"] = param("exact", doc="exact (root finding) or sampled")
    Ts: float = param(
        1e-3,
        doc="sampling period of sampled monitoring, in s (cpf and coordination: cpf.tick)",
        gt=0.0,
    )
    zoh_control: bool = param(
        False, doc="in sampled mode, also update the control only every Ts and hold it"
    )
