"""Shared fixtures and small test behaviours.

Every test process holds BLAS and OpenMP to one thread (`etcsim.threads`), as the command line
does: two test workers on two cores, each with a threaded BLAS, fight over the cores. Before
``pytest -n`` starts its workers, the controller compiles the numba kernels into their on-disk
cache once, so the workers load them instead of compiling (and writing) them side by side.
"""

from __future__ import annotations

import math
from pathlib import Path

from etcsim.threads import use_one_thread

use_one_thread()  # before numpy and scipy load their BLAS

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from etcsim.analysis.metrics import broadcast_times  # noqa: E402
from etcsim.engine import (  # noqa: E402
    LtiDynamics,
    Outgoing,
    Reset,
    SeedTree,
    Simulation,
    SolverSpec,
    Trigger,
)
from etcsim.engine.behaviour import TickGrid  # noqa: E402
from etcsim.scenario import load_scenario  # noqa: E402

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"


def pytest_sessionstart(session):
    """In the controller of ``pytest -n`` (or a plain run), fill numba's cache: a short
    compiled run of the six-agent scenario compiles the stepper and its right-hand side."""
    if hasattr(session.config, "workerinput"):
        return
    from etcsim.runner import simulate

    simulate(scenario("consensus_six_agents", "horizon=0.05"))


@pytest.fixture
def rng() -> np.random.Generator:
    """A fixed generator for tests that need random inputs."""
    return np.random.default_rng(12345)


@pytest.fixture
def tmp_run(tmp_path) -> Path:
    """A run folder path that does not exist yet."""
    return tmp_path / "run"


def scenario(name: str, *overrides: str, seed: int | None = None):
    """A shipped scenario with overrides."""
    return load_scenario(SCENARIOS / f"{name}.yaml", overrides, seed)


def broadcasts(run):
    """Broadcast instants per agent of a `RunResult` (index 0 for agent 1)."""
    return broadcast_times(run.events, run.topology.n)


class Ticker:
    """Broadcasts its tick count every `period` s; records every message it applies.

    z = [x] with x' = rate; no triggers unless `always_fire` (a Zeno trigger, g = 1).
    """

    def __init__(self, agent, period=math.inf, rate=0.0, always_fire=False, tick_after=None):
        self.agent = agent
        self.period = period
        self.z0 = np.zeros(1)
        self._lti = LtiDynamics(np.zeros((1, 1)), np.array([rate]))
        self.triggers = (
            (Trigger("always", lambda t, z: np.ones(np.shape(t))),) if always_fire else ()
        )
        self.applied: list[tuple[float, int, int]] = []
        self._tick_after = tick_after
        self.ticks = 0

    def lti(self):
        return self._lti

    def derivative(self, t, z):
        return self._lti.offset

    def next_tick(self, after):
        if self._tick_after is not None:
            return self._tick_after(after)
        return TickGrid(self.period).next(after) if math.isfinite(self.period) else math.inf

    def on_tick(self, t, z):
        self.ticks += 1
        return Reset(z, (Outgoing("tick", np.array([self.ticks]), 32),))

    def on_trigger(self, t, z, name):
        return Reset(z)

    def on_message(self, t, z, msg):
        self.applied.append((t, msg.src, msg.seq))
        return Reset(z)

    def on_topology(self, t, z, adjacency):
        return Reset(z)

    def sample(self, t, z):
        return {self.agent: {"x": z[0]}}

    def position(self, z):
        return np.array([z[0], 0.0])


def run_behaviours(behaviours, topology, channel, t_end=1.0, seed=0, **solver):
    """Simulate test behaviours and return the simulation."""
    sim = Simulation(
        behaviours, topology, channel, SolverSpec(**solver), t_end, SeedTree(seed), output_dt=0.1
    )
    sim.run()
    return sim
