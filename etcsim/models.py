"""Registry of mechanisms, keyed by the scenario's ``model:`` name.

A mechanism is a module-level object with:

* ``Params``: its configuration class: the scenario section named after the model, or after
  its ``section`` attribute where several models share one (``cpf`` and ``coordination``);
* ``check(scenario) -> list[(key, message)]``: semantic checks of the scenario;
* ``behaviours(scenario, topology, topologies, seeds) -> list[Behaviour]``;
* ``metrics(scenario, topology, events, signals, records, reports) -> dict``: the summary's
  ``metrics``, where ``records`` is the per-event records table and ``reports`` maps agent ids
  to what each behaviour's ``report()`` returned;
* ``figures(scenario, topology, events, signals, records, folder) -> list[Path]``;
* ``error_metric``: the metric on the error axis of sweep charts;
* optionally ``message_metric``: the column on their message axis (default ``broadcasts``);
* ``has_positions(scenario) -> bool``: whether the agents report positions, which a
  ``distance`` delay model needs (checked by the loader);
* optionally ``info(scenario) -> dict`` for ``etcsim info``;
* optionally ``design_report(scenario) -> dict`` for ``etcsim design``;
* optionally ``sampling_period(scenario) -> float``: ``monitoring.Ts`` of sampled monitoring
  where neither the file nor the command line gives one (the loader applies it).

The engine never imports a mechanism; only the runner looks them up here.
"""

from __future__ import annotations

from etcsim.consensus.mechanism import CONSENSUS
from etcsim.consensus.rendezvous import RENDEZVOUS
from etcsim.cpf.mechanism import COORDINATION, CPF

__all__ = ["MODELS", "section_of"]

MODELS = {
    "rendezvous": RENDEZVOUS,
    "consensus": CONSENSUS,
    "cpf": CPF,
    "coordination": COORDINATION,
}


def section_of(model: str) -> str:
    """The scenario key holding the model's parameters: its ``section``, else its name."""
    return getattr(MODELS[model], "section", model)
