"""Run one scenario: build the topology and behaviours, simulate, compute the summary.

The mechanism's ``metrics`` receives the run as one `etcsim.mechanisms.RunTables`. A run with
``channel.mac`` also gets the ``network`` block of spec 07 §10.1 in its summary; a mechanism
with the optional hook ``messages(scenario) -> {kind: MessageSpec}`` sizes its messages
(spec 07 §2.1).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field

import pyarrow as pa

from etcsim.analysis.metrics import event_summary
from etcsim.engine.simulation import SeedTree, Simulation
from etcsim.engine.topology import Topology
from etcsim.mechanisms import MECHANISMS, RunTables
from etcsim.scenario.schema import Scenario
from etcsim.threads import limit_threads

__all__ = ["RunResult", "simulate"]


@dataclass(frozen=True)
class RunResult:
    """What one run produced: its tables and its summary.

    ``estimates`` is the long table of the agents' estimates of their neighbours, one row per
    (t, agent, neighbour) (`etcsim.engine.trace.Trace.estimates_table`): only its key columns
    when the run recorded none. ``reports`` maps agent ids to what each behaviour's
    ``report()`` returned.
    """

    scenario: Scenario
    topology: Topology
    events: pa.Table
    signals: pa.Table
    records: pa.Table
    estimates: pa.Table
    summary: dict
    violations: tuple[tuple[float, int, str, float], ...] = ()
    reports: dict = field(default_factory=dict)

    @property
    def tables(self) -> RunTables:
        """The run as its mechanism's hooks receive it."""
        return RunTables(
            self.topology, self.events, self.signals, self.records, self.estimates, self.reports
        )


def simulate(scenario: Scenario, progress: Callable[[float], None] | None = None) -> RunResult:
    """Simulate `scenario` and summarise it (the contract of ``summary.json``), with one BLAS
    thread unless the user chose otherwise (`etcsim.threads.limit_threads`), whoever calls."""
    with limit_threads():
        return _simulate(scenario, progress)


def _simulate(scenario: Scenario, progress: Callable[[float], None] | None) -> RunResult:
    mechanism = MECHANISMS[scenario.model]
    seeds = SeedTree(scenario.seed)
    topology = Topology.from_spec(scenario.graph, seeds.sequence(SeedTree.TOPOLOGY, 0))
    changes = [
        (ev.t, Topology.from_spec(ev.graph, seeds.sequence(SeedTree.TOPOLOGY, k + 1)))
        for k, ev in enumerate(scenario.topology_events)
    ]
    behaviours = mechanism.behaviours(
        scenario, topology, [topology, *(tp for _, tp in changes)], seeds
    )
    messages = mechanism.messages(scenario) if hasattr(mechanism, "messages") else None
    sim = Simulation(
        behaviours,
        topology,
        scenario.channel,
        scenario.solver,
        scenario.horizon,
        seeds,
        scenario.output.dt,
        changes,
        progress,
        messages,
    )
    trace = sim.run()
    events, signals, records = trace.events_table(), trace.signals_table(), trace.records_table()
    estimates = trace.estimates_table()
    reports = {b.agent: b.report() for b in behaviours if hasattr(b, "report")}
    totals, agents = event_summary(events, topology.n)
    totals["violations"] = len(trace.violations)
    per_agent = Counter(v[1] for v in trace.violations)
    for i, counts in agents.items():
        counts["violations"] = per_agent[int(i) - 1]
    tables = RunTables(topology, events, signals, records, estimates, reports)
    metrics = mechanism.metrics(scenario, tables)
    for i, values in metrics.pop("agents", {}).items():
        agents[i].update(values)
    summary = {
        "scenario": scenario.name,
        "model": scenario.model,
        "seed": scenario.seed,
        "t_end": scenario.horizon,
        "totals": totals,
        "agents": agents,
        "metrics": metrics,
        "solver": dict(sorted(trace.counters.items())),
    }
    if sim.medium is not None:
        summary["network"] = sim.medium.summary(events)
    violations = tuple(trace.violations)
    return RunResult(
        scenario, topology, events, signals, records, estimates, summary, violations, reports
    )
