"""The scenario: engine-level settings common to every model, plus the model's own section.

In YAML the model's section sits under a key equal to the model name, e.g. ``rendezvous:``.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from etcsim.config import config, param
from etcsim.engine.channel import ChannelSpec
from etcsim.engine.settings import MonitoringSpec, SolverSpec
from etcsim.engine.topology import GraphSpec, TopologyEvent

__all__ = ["OutputSpec", "Scenario", "SweepSpec"]


@config
class OutputSpec:
    """What a run records."""

    dt: float = param(0.01, doc="step of the output grid of signals.parquet, in s", gt=0.0)
    estimates: bool = param(
        True,
        doc="record every agent's estimates of its neighbours in estimates.parquet, one row "
        "per link and grid instant",
    )
    max_rows: float = param(
        5e7,
        doc="most rows of signals.parquet (agents x (horizon / dt + 1)); a larger run is "
        "refused at validation",
        gt=0.0,
    )
    network_window: tuple[float, float] | None = param(
        None,
        doc="window [t0, t1] of figures/network_timeline.png, in s (none: three TDMA cycles "
        "or 60 s from 0, within the horizon)",
    )

    def check(self) -> list[tuple[str, str]]:
        """Cross-field checks: a network window ``0 <= t0 < t1``."""
        if self.network_window is not None:
            t0, t1 = self.network_window
            if not 0.0 <= t0 < t1:
                return [("network_window", f"expected 0 <= t0 < t1, found [{t0:g}, {t1:g}]")]
        return []

    def omitted_fields(self) -> tuple[str, ...]:
        """``network_window`` while it is unset: a run without a network resolves to the text
        it had before the network layer (spec 07 §1.4)."""
        return ("network_window",) if self.network_window is None else ()


@config
class SweepSpec:
    """Section ``sweep:``: what ``etcsim sweep`` varies unless the command line says otherwise.

    Values are lists or range strings such as ``logspace(-4, -1, 7)``.
    """

    grid: dict | None = param(None, doc="KEY: values; the cartesian product of all keys")
    zip: dict | None = param(None, doc="KEY: values; varied together, all the same length")
    seeds: int | tuple[int, ...] | str = param(
        1,
        doc="seeds per point: a count spawned from the scenario's seed, or the seeds (a list, "
        "comma-separated integers or range(start, stop))",
        ge=1,
    )


@config
class Scenario:
    """A whole scenario file, validated."""

    name: str = param(doc="scenario name, used for the default run folder")
    description: str = param("", doc="one line shown by etcsim list")
    model: str = param(doc="the mechanism, e.g. rendezvous; its section is the key of that name")
    seed: int = param(0, doc="root seed of the run's SeedSequence tree", ge=0)
    horizon: float = param(doc="simulated time span [0, horizon], in s", gt=0.0)
    graph: GraphSpec = param(doc="communication graph")
    channel: ChannelSpec = param(default_factory=ChannelSpec, doc="channel models")
    monitoring: MonitoringSpec = param(default_factory=MonitoringSpec, doc="trigger monitoring")
    solver: SolverSpec = param(default_factory=SolverSpec, doc="numerical settings")
    output: OutputSpec = param(default_factory=OutputSpec, doc="output settings")
    topology_events: tuple[TopologyEvent, ...] = param(
        (), doc="scheduled topology changes [{t, graph}, ...]"
    )
    sweep: SweepSpec | None = param(None, doc="default sweep of etcsim sweep")
    params: Any = dataclasses.field(
        default=None, metadata={"doc": "the model's own section", "internal": True}
    )
