"""Registry of mechanisms, keyed by the scenario's ``model:`` name.

A mechanism is a module-level object that satisfies `Mechanism`: the one contract between etcsim
and every model, built-in or plug-in. It receives a finished run as one `RunTables`, which grows
new tables (the network layer's transmissions, say) with defaults, so no mechanism breaks when
one is added; etcsim never inspects a hook's signature.

Plug-ins: an installed distribution adds models through the entry-point group
``etcsim.mechanisms``, one entry point per model: its name is the ``model:`` name and its value
(``module:object``) a mechanism as above. `MECHANISMS` finds them on first use, in each process
(sweep workers too), and lists them after the built-in models. A plug-in that fails to import,
lacks a required attribute, takes the name of a built-in model or of an earlier plug-in (it
never replaces one), or whose name or section is a common scenario key (``graph``, ``channel``,
...) is left out; `mechanism_entries` keeps it, with one line saying why.
Delay and loss models are open to plug-ins the same way (`etcsim.engine.channel`).

The engine never imports a mechanism; only the runner looks them up here.
"""

from __future__ import annotations

import dataclasses
import importlib
from collections.abc import Iterator, Mapping, Sequence
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar, Protocol, runtime_checkable

from etcsim import plugins

if TYPE_CHECKING:
    import pyarrow as pa

    from etcsim.engine.simulation import SeedTree
    from etcsim.engine.topology import Topology
    from etcsim.scenario.schema import Scenario

__all__ = [
    "BUILTIN_MECHANISMS",
    "ENTRY_POINT_GROUP",
    "MECHANISMS",
    "OPTIONAL_HOOKS",
    "REQUIRED_HOOKS",
    "Mechanism",
    "MechanismEntry",
    "RunTables",
    "mechanism_entries",
    "section_of",
]


@dataclasses.dataclass(frozen=True)
class RunTables:
    """What a finished run hands its mechanism's `Mechanism.metrics` and `Mechanism.figures`.

    New tables are added as fields with defaults, so a mechanism that reads the ones it knows
    keeps working. ``companions`` runs of `Mechanism.figures` come as `RunTables` too.

    Parameters
    ----------
    topology : Topology
        The initial communication graph.
    events : pyarrow.Table
        The event log (``events.parquet``): broadcasts, deliveries, drops, stale messages.
    signals : pyarrow.Table
        The agents' signals on the output grid (``signals.parquet``).
    records : pyarrow.Table
        The values that exist only at events (``records.parquet``).
    estimates : pyarrow.Table
        The agents' estimates of their neighbours on the output grid, one row per t, agent and
        neighbour (``estimates.parquet``; only its key columns when none were recorded).
    reports : dict
        Agent id -> what that behaviour's ``report()`` returned (behaviours without one are
        absent).
    """

    topology: Topology
    events: pa.Table
    signals: pa.Table
    records: pa.Table
    estimates: pa.Table
    reports: Mapping[int, Any] = dataclasses.field(default_factory=dict)


@runtime_checkable
class Mechanism(Protocol):
    """The contract of a mechanism: the hooks etcsim calls, required and optional.

    Required (`REQUIRED_HOOKS`; a plug-in without one is left out):

    * ``Params``: the configuration class (`etcsim.config.config`) of the scenario section
      named after the model, or after ``section`` where several models share one (``cpf`` and
      ``coordination``);
    * ``error_metric``: the metric on the error axis of sweep charts;
    * `check`, `has_positions`, `behaviours`, `metrics`, `figures` (below).

    Optional (`OPTIONAL_HOOKS`; etcsim looks for them with ``hasattr``):

    * ``section: str``: the scenario key of ``Params`` when it is not the model's name;
    * ``message_metric: str``: the column on the sweep charts' message axis (default
      ``broadcasts``);
    * ``info(scenario) -> dict``: the report of ``etcsim info``;
    * ``design_report(scenario) -> dict``: the gain design of ``etcsim design``;
    * ``tick_periods(scenario) -> {key: period}``: the periodic grids the model will run,
      which the loader holds to ``solver.max_ticks`` instants over the horizon;
    * ``sampling_period(scenario) -> float``: ``monitoring.Ts`` of sampled monitoring where
      neither the file nor the command line gives one (the loader applies it);
    * ``companions(scenario) -> {label: Scenario}``: other scenarios whose runs `figures`
      draws beside this one (consensus: the other communication laws, Fig. 2.8); etcsim
      simulates them and passes their `RunTables` as ``companions``;
    * ``messages(scenario) -> {kind: etcsim.network.MessageSpec}``: the message kinds the model
      sends and their payload counts, which size them on a network (spec 07 §2.1); an
      undeclared kind is sized by its ``Outgoing.size_bits``.
    """

    Params: ClassVar[type]
    error_metric: ClassVar[str]

    def check(self, scenario: Scenario) -> list[tuple[str, str]]:
        """Semantic checks of a scenario: ``(key, message)`` pairs, empty when it is valid."""

    def has_positions(self, scenario: Scenario) -> bool:
        """Whether the agents report positions, which a ``distance`` delay model needs."""

    def behaviours(
        self,
        scenario: Scenario,
        topology: Topology,
        topologies: Sequence[Topology],
        seeds: SeedTree,
    ) -> list:
        """One behaviour per agent (`etcsim.engine.behaviour`); `topologies` lists the initial
        graph and those of the scheduled topology events, `seeds` the run's seed tree."""

    def metrics(self, scenario: Scenario, run: RunTables) -> dict:
        """The summary's ``metrics``; an entry ``agents``, ``{"1": {name: value}, ...}``, goes
        into the summary's per-agent entries instead."""

    def figures(
        self,
        scenario: Scenario,
        run: RunTables,
        folder: Path,
        companions: Mapping[str, RunTables] | None = None,
    ) -> list[Path]:
        """Draw the model's figures into `folder`; returns their paths. `companions` holds the
        runs of ``companions(scenario)`` where the mechanism has that hook, else None."""


REQUIRED_HOOKS = (
    "Params",
    "error_metric",
    "check",
    "has_positions",
    "behaviours",
    "metrics",
    "figures",
)
"""The attributes every mechanism has (`Mechanism`)."""

OPTIONAL_HOOKS = (
    "section",
    "message_metric",
    "info",
    "design_report",
    "tick_periods",
    "sampling_period",
    "companions",
    "messages",
)
"""The attributes a mechanism may have (`Mechanism`)."""

ENTRY_POINT_GROUP = "etcsim.mechanisms"

# Where each built-in mechanism lives: imported on first use, so that a rendezvous run never
# loads CasADi (the path-following models) and a command that runs no model loads none.
_BUILTIN_PLACES = {
    "rendezvous": ("etcsim.consensus.rendezvous", "RENDEZVOUS"),
    "consensus": ("etcsim.consensus.mechanism", "CONSENSUS"),
    "cpf": ("etcsim.cpf.mechanism", "CPF"),
    "coordination": ("etcsim.cpf.mechanism", "COORDINATION"),
    "ranging": ("etcsim.observability.mechanism", "RANGING"),
    "dec": ("etcsim.dec.mechanism", "DEC"),
    "dec_coordination": ("etcsim.dec.mechanism", "DEC_COORDINATION"),
    "slap": ("etcsim.slap.mechanism", "SLAP"),
    "traffic": ("etcsim.traffic.mechanism", "TRAFFIC"),
}


class _Builtins(Mapping):
    """The built-in mechanisms by name, each module imported when its model is first asked for."""

    def __getitem__(self, name: str) -> Any:
        module, attribute = _BUILTIN_PLACES[name]
        return getattr(importlib.import_module(module), attribute)

    def __contains__(self, name: object) -> bool:
        return name in _BUILTIN_PLACES

    def __iter__(self) -> Iterator[str]:
        return iter(_BUILTIN_PLACES)

    def __len__(self) -> int:
        return len(_BUILTIN_PLACES)


BUILTIN_MECHANISMS = _Builtins()
"""The models shipped with etcsim, which the README's scenario reference documents."""


@dataclasses.dataclass(frozen=True)
class MechanismEntry:
    """One model name of the registry and where it comes from.

    Parameters
    ----------
    name : str
        The ``model:`` name.
    origin : str
        ``built-in``, or the plug-in's distribution name and version.
    mechanism : object or None
        The mechanism; None when the plug-in is broken.
    error : str or None
        Why a broken plug-in is left out, one line naming its entry point; None when it works.
    """

    name: str
    origin: str
    mechanism: Any = None
    error: str | None = None


def _plugin(entry_point: metadata.EntryPoint, names: set[str], keys: set[str]) -> MechanismEntry:
    """Load one entry point of `ENTRY_POINT_GROUP`.

    Parameters
    ----------
    entry_point : importlib.metadata.EntryPoint
        The plug-in's entry point.
    names : set of str
        Model names already in use: the built-in ones and the earlier plug-ins.
    keys : set of str
        The common scenario keys, which no model name or section may be.
    """
    name, origin = entry_point.name, plugins.origin(entry_point)

    def broken(reason: str) -> MechanismEntry:
        return MechanismEntry(name, origin, error=f"{plugins.where(entry_point)}: {reason}")

    if name in names or name in keys:
        taken = "a scenario key" if name in keys else "a model name in use"
        return broken(f"expected a new model name, found {name!r}, {taken}")
    mechanism, failure = plugins.load(entry_point)
    if failure is not None:
        return broken(failure)
    missing = [attribute for attribute in REQUIRED_HOOKS if not hasattr(mechanism, attribute)]
    if missing:
        return broken(f"expected a mechanism, found an object without {', '.join(missing)}")
    section = getattr(mechanism, "section", name)
    if section in keys:
        return broken(f"expected a section that is not a scenario key, found {section!r}")
    return MechanismEntry(name, origin, mechanism)


def _discover() -> tuple[MechanismEntry, ...]:
    """The built-in models, then every plug-in of `ENTRY_POINT_GROUP` in ``sys.path`` order."""
    from etcsim.scenario.schema import Scenario

    entries = [MechanismEntry(name, "built-in", m) for name, m in BUILTIN_MECHANISMS.items()]
    # A model's section sits beside the common keys in the scenario file.
    keys = {f.name for f in dataclasses.fields(Scenario)}
    names = set(BUILTIN_MECHANISMS)
    for entry_point in metadata.entry_points(group=ENTRY_POINT_GROUP):
        entry = _plugin(entry_point, names, keys)
        names |= {entry.name} if entry.error is None else set()
        entries.append(entry)
    return tuple(entries)


class _Registry(plugins.Registry):
    """The working models by name, built-in first, plug-ins found on first use."""

    def _discover(self) -> tuple[MechanismEntry, ...]:
        return _discover()

    def _value(self, entry: MechanismEntry) -> Any:
        return entry.mechanism


MECHANISMS = _Registry(BUILTIN_MECHANISMS)
"""The mechanisms by ``model:`` name: `BUILTIN_MECHANISMS`, then the working plug-ins."""


def mechanism_entries() -> tuple[MechanismEntry, ...]:
    """Every model name with its origin, broken plug-ins included (``etcsim list --models``)."""
    return MECHANISMS.entries()


def section_of(model: str) -> str:
    """The scenario key holding the model's parameters: its ``section``, else its name."""
    return getattr(MECHANISMS[model], "section", model)
