"""Registry of mechanisms, keyed by the scenario's ``model:`` name.

A mechanism is a module-level object with:

* ``Params``: its configuration class: the scenario section named after the model, or after
  its ``section`` attribute where several models share one (``cpf`` and ``coordination``);
* ``check(scenario) -> list[(key, message)]``: semantic checks of the scenario;
* ``behaviours(scenario, topology, topologies, seeds) -> list[Behaviour]``;
* ``metrics(scenario, topology, events, signals, records, reports) -> dict``: the summary's
  ``metrics``, where ``records`` is the per-event records table and ``reports`` maps agent ids
  to what each behaviour's ``report()`` returned; a ``metrics`` with a further parameter
  ``estimates`` gets the estimates table there (one row per t, agent and neighbour); an entry
  ``agents`` of the returned dict, ``{"1": {name: value}, ...}``, goes into the summary's
  per-agent entries instead of its metrics;
* ``figures(scenario, topology, events, signals, records, folder) -> list[Path]``;
* ``error_metric``: the metric on the error axis of sweep charts;
* optionally ``message_metric``: the column on their message axis (default ``broadcasts``);
* ``has_positions(scenario) -> bool``: whether the agents report positions, which a
  ``distance`` delay model needs (checked by the loader);
* optionally ``info(scenario) -> dict`` for ``etcsim info``;
* optionally ``design_report(scenario) -> dict`` for ``etcsim design``;
* optionally ``tick_periods(scenario) -> {key: period}``: the periodic grids the model will run,
  which the loader holds to ``solver.max_ticks`` instants over the horizon;
* optionally ``sampling_period(scenario) -> float``: ``monitoring.Ts`` of sampled monitoring
  where neither the file nor the command line gives one (the loader applies it).

Plug-ins: an installed distribution adds models through the entry-point group
``etcsim.mechanisms``, one entry point per model: its name is the ``model:`` name and its value
(``module:object``) a mechanism as above. `MODELS` finds them on first use, in each process
(sweep workers too), and lists them after the built-in models. A plug-in that fails to import,
lacks a required attribute, takes the name of a built-in model or of an earlier plug-in (it
never replaces one), or whose name or section is a common scenario key (``graph``, ``channel``,
...) is left out; `model_entries` keeps it, with one line saying why.
Delay and loss models are open to plug-ins the same way (`etcsim.engine.channel`).

The engine never imports a mechanism; only the runner looks them up here.
"""

from __future__ import annotations

import dataclasses
import importlib
from collections.abc import Iterator, Mapping
from importlib import metadata
from typing import Any

from etcsim import plugins

__all__ = [
    "BUILTIN_MODELS",
    "ENTRY_POINT_GROUP",
    "MODELS",
    "ModelEntry",
    "model_entries",
    "section_of",
]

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


BUILTIN_MODELS = _Builtins()
"""The models shipped with etcsim, which the README's scenario reference documents."""

# The attributes every mechanism has (the module docstring); the others are optional.
_REQUIRED = ("Params", "check", "behaviours", "metrics", "figures", "error_metric", "has_positions")


@dataclasses.dataclass(frozen=True)
class ModelEntry:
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


def _plugin(entry_point: metadata.EntryPoint, names: set[str], keys: set[str]) -> ModelEntry:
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

    def broken(reason: str) -> ModelEntry:
        return ModelEntry(name, origin, error=f"{plugins.where(entry_point)}: {reason}")

    if name in names or name in keys:
        taken = "a scenario key" if name in keys else "a model name in use"
        return broken(f"expected a new model name, found {name!r}, {taken}")
    mechanism, failure = plugins.load(entry_point)
    if failure is not None:
        return broken(failure)
    missing = [attribute for attribute in _REQUIRED if not hasattr(mechanism, attribute)]
    if missing:
        return broken(f"expected a mechanism, found an object without {', '.join(missing)}")
    section = getattr(mechanism, "section", name)
    if section in keys:
        return broken(f"expected a section that is not a scenario key, found {section!r}")
    return ModelEntry(name, origin, mechanism)


def _discover() -> tuple[ModelEntry, ...]:
    """The built-in models, then every plug-in of `ENTRY_POINT_GROUP` in ``sys.path`` order."""
    from etcsim.scenario.schema import Scenario

    entries = [ModelEntry(name, "built-in", m) for name, m in BUILTIN_MODELS.items()]
    # A model's section sits beside the common keys in the scenario file.
    keys = {f.name for f in dataclasses.fields(Scenario)}
    names = set(BUILTIN_MODELS)
    for entry_point in metadata.entry_points(group=ENTRY_POINT_GROUP):
        entry = _plugin(entry_point, names, keys)
        names |= {entry.name} if entry.error is None else set()
        entries.append(entry)
    return tuple(entries)


class _Registry(Mapping):
    """The working models by name, built-in first, plug-ins found on first use."""

    def __init__(self) -> None:
        self._entries: tuple[ModelEntry, ...] | None = None
        self._working: dict[str, Any] = {}

    def entries(self) -> tuple[ModelEntry, ...]:
        """Every entry, broken plug-ins included; discovers the plug-ins on the first call."""
        if self._entries is None:
            self._entries = _discover()
            self._working = {e.name: e.mechanism for e in self._entries if e.error is None}
        return self._entries

    def __getitem__(self, name: str) -> Any:
        if name in BUILTIN_MODELS:  # no plug-in may take a built-in name: no need to look
            return BUILTIN_MODELS[name]
        self.entries()
        return self._working[name]

    def __contains__(self, name: object) -> bool:
        return name in BUILTIN_MODELS or name in self._names()

    def _names(self) -> dict[str, Any]:
        self.entries()
        return self._working

    def __iter__(self) -> Iterator[str]:
        self.entries()
        return iter(self._working)

    def __len__(self) -> int:
        self.entries()
        return len(self._working)


MODELS = _Registry()
"""The mechanisms by ``model:`` name: `BUILTIN_MODELS`, then the working plug-ins."""


def model_entries() -> tuple[ModelEntry, ...]:
    """Every model name with its origin, broken plug-ins included (``etcsim list --models``)."""
    return MODELS.entries()


def section_of(model: str) -> str:
    """The scenario key holding the model's parameters: its ``section``, else its name."""
    return getattr(MODELS[model], "section", model)
