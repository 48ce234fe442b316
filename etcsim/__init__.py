"""etcsim: a discrete-event simulator for networks of agents with event-triggered communication.

The Python API (`etcsim.api`), loaded on first use so that ``import etcsim`` stays fast:

* ``etcsim.load(scenario, *, overrides=None, seed=None) -> Scenario``
* ``etcsim.run(scenario, *, overrides=None, seed=None, out=None, plot=False, progress=False)
  -> Run``
* ``etcsim.sweep(scenario, *, out, grid=None, zipped=None, seeds=None, ...) -> Sweep``

Errors are those of `etcsim.errors`: `ScenarioError` (bad input, with ``file`` and ``key``),
`SchedulingError`, `ZenoError`, all `EtcsimError`.
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

__all__ = [
    "EtcsimError",
    "Run",
    "ScenarioError",
    "SchedulingError",
    "Sweep",
    "ZenoError",
    "load",
    "run",
    "sweep",
]

_LAZY = {
    "load": "etcsim.api",
    "run": "etcsim.api",
    "sweep": "etcsim.api",
    "Run": "etcsim.api",
    "Sweep": "etcsim.api",
    "EtcsimError": "etcsim.errors",
    "ScenarioError": "etcsim.errors",
    "SchedulingError": "etcsim.errors",
    "ZenoError": "etcsim.errors",
}


def __getattr__(name: str):
    # PEP 562: the API pulls in numpy, scipy and simpy; a bare `import etcsim` (the CLI's
    # start, a plug-in's metadata lookup) does not pay for them.
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'etcsim' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *_LAZY])
