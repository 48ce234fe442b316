"""Parameter sweeps: grids of scenario overrides times seeds, run locally or on Dask."""

from etcsim.sweeps.grid import SweepPoint, parse_values, plan_points
from etcsim.sweeps.runner import SweepResult, run_sweep

__all__ = ["SweepPoint", "SweepResult", "parse_values", "plan_points", "run_sweep"]
