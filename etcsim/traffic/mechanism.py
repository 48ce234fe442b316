r"""The ``traffic`` mechanism (spec 07 §8): senders of ``data`` messages, for the closed forms.

Section ``traffic:``: Poisson arrivals (rate per agent, from each agent's own stream) or
scripted instants, the payload numbers of a message, fixed positions, the window of the
arrivals and the sink whose deliveries are the throughput. Metrics, with :math:`D` = stop -
start and :math:`\bar T` the airtime of ``data`` on the scenario's modem (None without a MAC):
``arrival_load`` = broadcasts :math:`\bar T / D`, ``channel_traffic`` G = transmissions
:math:`\bar T / D`, ``throughput`` S = deliveries at the sink :math:`\bar T / D`,
``success_ratio`` = deliveries / (transmissions x logical receivers).
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

import numpy as np
import pyarrow.compute as pc

from etcsim.analysis.figures import plot_raster
from etcsim.config import config, param
from etcsim.engine.topology import Topology
from etcsim.mechanisms import RunTables
from etcsim.network import MessageSpec
from etcsim.network.phy import airtime
from etcsim.network.sizes import message_bits
from etcsim.traffic.agent import TrafficSource, poisson_arrivals

__all__ = ["TRAFFIC", "TrafficParams"]


@config
class TrafficParams:
    """Section ``traffic:`` of a scenario (spec 07 §8)."""

    process: Literal["poisson", "scripted"] = param(
        "poisson", doc="poisson: exponential gaps from each agent's stream; scripted: times"
    )
    rate: float | tuple[float, ...] = param(
        0.0,
        doc="Poisson arrivals per second (poisson): one per agent, or one value for every agent "
        "with an out-neighbour",
    )
    times: dict = param(
        default_factory=dict,
        doc="{agent: [t, ...]}: send instants of 1-based agents (scripted; t0 is sent at start)",
    )
    numbers: int = param(0, doc="payload numbers of a data message (B = 64 + 32 n)", ge=0, le=4096)
    positions: tuple[tuple[float, ...], ...] | None = param(
        None, doc="fixed positions, one row per agent, m (for distances, range, acoustic)"
    )
    start: float = param(0.0, doc="start of the Poisson arrivals, s", ge=0.0)
    stop: float | None = param(None, doc="end of the Poisson arrivals, s (none: the horizon)")
    sink: int | None = param(None, doc="the 1-based agent whose deliveries are the throughput S")


def _rates(p: TrafficParams, topology: Topology) -> list[float]:
    """Each agent's Poisson rate: one per agent, or the one value for every agent with an
    out-neighbour (a sink sends nothing)."""
    if isinstance(p.rate, float | int):
        return [
            float(p.rate) if len(topology.out_neighbours(i)) else 0.0 for i in range(topology.n)
        ]
    return [float(r) for r in p.rate]


class _Traffic:
    """The ``traffic`` mechanism."""

    Params = TrafficParams
    error_metric = "success_ratio"
    message_metric = "broadcasts"

    def check(self, scenario) -> list[tuple[str, str]]:
        """Rates, instants, positions, the window and the sink against the graph (§13)."""
        p, horizon = scenario.params, scenario.horizon
        topology = Topology.from_spec(scenario.graph)
        n = topology.n
        if not isinstance(p.rate, float | int) and len(p.rate) != n:
            return [("traffic.rate", f"expected one rate per agent ({n}), found {len(p.rate)}")]
        if min(_rates(p, topology)) < 0.0:
            return [("traffic.rate", "expected rates >= 0")]
        for key, times in p.times.items():
            if not (isinstance(key, int) and 1 <= key <= n):
                return [("traffic.times", f"expected agent ids in [1, {n}], found {key!r}")]
            values = list(times) if isinstance(times, list | tuple) else None
            if values is None or not all(isinstance(t, int | float) for t in values):
                return [(f"traffic.times.{key}", "expected a list of instants in s")]
            if any(b < a for a, b in zip(values, values[1:], strict=False)):
                return [(f"traffic.times.{key}", "expected non-decreasing instants")]
            if values and not (0.0 <= values[0] and values[-1] <= horizon):
                return [(f"traffic.times.{key}", f"expected instants in [0, {horizon:g}]")]
        if p.positions is not None:
            if len(p.positions) != n:
                return [("traffic.positions", f"expected {n} rows, found {len(p.positions)}")]
            if {len(row) for row in p.positions} - {2, 3} or len({len(r) for r in p.positions}) > 1:
                return [("traffic.positions", "expected rows of 2 or 3 coordinates, all alike")]
        stop = horizon if p.stop is None else p.stop
        if not 0.0 <= p.start < stop <= horizon:
            return [
                (
                    "traffic.stop",
                    f"expected 0 <= start < stop <= horizon {horizon:g}, found start "
                    f"{p.start:g}, stop {stop:g}",
                )
            ]
        if p.sink is not None and not 1 <= p.sink <= n:
            return [("traffic.sink", f"expected an agent id in [1, {n}], found {p.sink}")]
        return []

    def has_positions(self, scenario) -> bool:
        """Where the scenario gives them."""
        return scenario.params.positions is not None

    def messages(self, scenario) -> dict[str, MessageSpec]:
        """``data`` with ``numbers`` numbers, sent by the agents with arrivals (spec 07 §8)."""
        p = scenario.params
        if p.process == "poisson":
            senders = tuple(
                i for i, r in enumerate(_rates(p, Topology.from_spec(scenario.graph))) if r > 0.0
            )
        else:
            senders = tuple(sorted(k - 1 for k, times in p.times.items() if times))
        return {"data": MessageSpec(p.numbers, senders=senders)}

    def behaviours(self, scenario, topology, topologies, seeds):
        """One source per agent, its arrivals drawn now from its own stream."""
        p = scenario.params
        stop = scenario.horizon if p.stop is None else p.stop
        out = []
        for i, rate in enumerate(_rates(p, topology)):
            if p.process == "poisson":
                arrivals = poisson_arrivals(rate, p.start, stop, seeds.agent_rng(i))
            else:
                arrivals = p.times.get(i + 1, ())
            position = None if p.positions is None else p.positions[i]
            out.append(TrafficSource(i, arrivals, p.numbers, position))
        return out

    def metrics(self, scenario, run: RunTables) -> dict:
        """Spec 07 §8: offered load, G, S and the success ratio (None without a MAC)."""
        p, channel, events = scenario.params, scenario.channel, run.events
        kinds = events.column("kind")
        count = {k: int(pc.sum(pc.equal(kinds, k)).as_py() or 0) for k in ("broadcast", "deliver")}
        metrics = {"arrival_load": None, "channel_traffic": None, "throughput": None}
        metrics["success_ratio"] = None
        if not channel.network:
            return metrics
        declared = self.messages(scenario)
        t_air = airtime(
            message_bits("data", declared, channel.encoding, channel.sizes, None), channel.phy
        )
        stop = scenario.horizon if p.stop is None else p.stop
        scale = t_air / (stop - p.start)
        starts = events.filter(pc.equal(kinds, "tx_start")).column("agent").to_numpy() - 1
        fanout = np.array([len(run.topology.out_neighbours(i)) for i in range(run.topology.n)])
        receptions = int(fanout[starts].sum()) if len(starts) else 0
        metrics["arrival_load"] = count["broadcast"] * scale
        metrics["channel_traffic"] = len(starts) * scale
        if p.sink is not None:
            delivered = pc.and_(
                pc.equal(kinds, "deliver"), pc.equal(events.column("agent"), p.sink)
            )
            metrics["throughput"] = int(pc.sum(delivered).as_py() or 0) * scale
        metrics["success_ratio"] = count["deliver"] / receptions if receptions else None
        return metrics

    def figures(self, scenario, run: RunTables, folder: Path, companions=None) -> list[Path]:
        """The broadcast raster (the network timeline comes with a MAC)."""
        return [
            plot_raster(run.events, run.topology.n, scenario.horizon, folder / "broadcasts.png")
        ]


TRAFFIC = _Traffic()
