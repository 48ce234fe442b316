"""Scenario files: YAML validated into frozen, typed configuration objects."""

from etcsim.scenario.loader import (
    apply_overrides,
    dump_scenario,
    load_raw,
    load_scenario,
    parse_scenario,
)
from etcsim.scenario.schema import OutputSpec, Scenario
from etcsim.scenario.typed import build, to_data

__all__ = [
    "OutputSpec",
    "Scenario",
    "apply_overrides",
    "build",
    "dump_scenario",
    "load_raw",
    "load_scenario",
    "parse_scenario",
    "to_data",
]
