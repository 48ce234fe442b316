"""Registry of mechanisms, keyed by the scenario's ``model:`` name.

A mechanism is a module-level object with:

* ``Params``: its configuration class (the scenario section named after the model);
* ``check(scenario, topology) -> list[(key, message)]``: semantic checks of the scenario;
* ``behaviours(scenario, topology, topologies, seeds) -> list[Behaviour]``;
* ``metrics(scenario, topology, events, signals) -> dict``: the summary's ``metrics``;
* ``figures(scenario, topology, events, signals, folder) -> list[Path]``.

The engine never imports a mechanism; only the runner looks them up here.
"""

from __future__ import annotations

from etcsim.consensus.rendezvous import RENDEZVOUS

__all__ = ["MODELS"]

MODELS = {"rendezvous": RENDEZVOUS}
