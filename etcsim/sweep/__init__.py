"""Parameter sweeps: grids of scenario overrides times seeds, run locally or on Dask."""

from etcsim.sweep.grid import SweepPoint, parse_values, plan_points
from etcsim.sweep.runner import SweepResult, run_sweep

__all__ = ["SweepPoint", "SweepResult", "parse_values", "plan_points", "run_sweep"]
