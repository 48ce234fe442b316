"""Chapter 1 rendezvous (Example 1.1): the consensus mechanism with A = 0, f = 0, B = I, K = -I.

Agent i moves as x_i' = u_i in R^d (1.1) and holds the last received position of each
in-neighbour, a zero-order hold (1.3), which is the nominal model x' = 0. Law (1.4):

    u_i = -k sum_j a_ij (x_i - xhat_ij),

i.e. ETC-A with c K = -k I. Communication ``etc`` broadcasts when ||x_i - xhat_i|| >= h(t) (1.5);
``periodic`` every ``period`` seconds; ``continuous`` runs law (1.2) as one network ODE with no
messages. Every segment is linear time invariant, so the engine propagates it exactly. Initial
estimates equal the true initial positions (spec 02 §4.1: the t0 broadcast is assumed, not
simulated or counted).
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

import numpy as np

from etcsim.analysis.figures import plot_raster, plot_series, plot_trajectories
from etcsim.analysis.metrics import disagreement, signal_matrix, xi_norm
from etcsim.config import config, param
from etcsim.consensus.mechanism import build_behaviours, check_graphs, common_metrics
from etcsim.consensus.model import AgentModel, ZeroTerm
from etcsim.mechanisms import RunTables
from etcsim.network import MessageSpec
from etcsim.triggers import ConstantThreshold, Threshold

__all__ = ["RENDEZVOUS", "RendezvousParams"]

_DEFAULT_POSITIONS = ((-4.0, 4.0), (5.0, 3.0), (4.0, -5.0), (-3.0, -4.0))
_LAWS = {"etc": "etc_a", "periodic": "periodic", "continuous": "continuous"}


@config
class RendezvousParams:
    """Section ``rendezvous:`` of a scenario (spec 02 §8.2)."""

    initial_positions: tuple[tuple[float, ...], ...] = param(
        _DEFAULT_POSITIONS, doc="initial position of each agent, one row per agent"
    )
    gain: float = param(1.0, doc="gain k of law (1.4)", gt=0.0)
    communication: Literal["etc", "periodic", "continuous"] = param(
        "etc", doc="event-triggered, periodic or continuous communication"
    )
    period: float = param(0.1, doc="broadcast period of periodic communication, in s", gt=0.0)
    threshold: Threshold = param(
        default_factory=lambda: ConstantThreshold(value=0.5), doc="trigger threshold h(t)"
    )
    ubar_step: float = param(
        2e-4,
        doc="step for sup ||u|| of the a-posteriori inter-event bound, in s (0: off)",
        ge=0.0,
    )

    def check(self) -> list[tuple[str, str]]:
        """Cross-field checks: every position has the same dimension."""
        dims = {len(p) for p in self.initial_positions}
        if len(dims) != 1 or 0 in dims:
            return [("initial_positions", f"expected rows of one positive length, found {dims}")]
        return []

    def model(self) -> AgentModel:
        """Single integrators: A = 0, B = I, f = 0."""
        d = len(self.initial_positions[0])
        return AgentModel.from_spec(np.zeros((d, d)), np.eye(d), ZeroTerm(), 0.0)


class _Rendezvous:
    """The ``rendezvous`` mechanism (see `etcsim.mechanisms`)."""

    Params = RendezvousParams
    error_metric = "disagreement_final"  # the default error axis of sweep charts

    def tick_periods(self, scenario) -> dict[str, float]:
        """The periodic broadcast grid."""
        p = scenario.params
        return {"rendezvous.period": p.period} if p.communication == "periodic" else {}

    def messages(self, scenario) -> dict[str, MessageSpec]:
        """``state``: the position, d numbers (spec 07 §2.2); none with continuous law."""
        p = scenario.params
        if p.communication == "continuous":
            return {}
        period = p.period if p.communication == "periodic" else None
        return {"state": MessageSpec(len(p.initial_positions[0]), period=period, refresh=True)}

    def check(self, scenario) -> list[tuple[str, str]]:
        """The graph is strongly connected and matches the number of agents."""
        n = len(scenario.params.initial_positions)
        return check_graphs(scenario, n, "rendezvous.initial_positions")

    def has_positions(self, scenario) -> bool:
        """Yes: an agent's state is its position (the continuous network sends no messages)."""
        return True

    def behaviours(self, scenario, topology, topologies, seeds):
        """Consensus agents with c K = -k I and the ZOH estimator."""
        p = scenario.params
        model = p.model()
        return build_behaviours(
            np.array(p.initial_positions, dtype=float),
            model,
            -p.gain * np.eye(model.n),
            _LAWS[p.communication],
            topology,
            topologies,
            threshold=p.threshold,
            period=p.period,
            monitoring=scenario.monitoring,
            ubar_step=p.ubar_step,
            record_estimates=scenario.output.estimates,
        )

    def metrics(self, scenario, run: RunTables) -> dict:
        """disagreement_final (V of spec 02 §7), xi norms, confinement, §6.5 bound ratio."""
        p = scenario.params
        topology = run.topology
        t, x = signal_matrix(run.signals, "x", topology.n)
        xi = xi_norm(x, topology)
        out = {
            "disagreement_final": float(disagreement(x, topology)[-1]),
            "xi_norm_max_second_half": float(xi[t >= 0.5 * scenario.horizon].max()),
        }
        out.update(common_metrics(scenario, run, p.model(), p.communication == "etc"))
        return out

    def figures(self, scenario, run: RunTables, folder: Path, companions=None) -> list[Path]:
        """Trajectories, broadcast raster (Fig. 1.8b) and V(t) (Fig. 1.8a)."""
        topology, events, signals = run.topology, run.events, run.signals
        t, x = signal_matrix(signals, "x", topology.n)
        return [
            plot_trajectories(x, folder / "trajectories.png", "Rendezvous trajectories"),
            plot_raster(events, topology.n, scenario.horizon, folder / "broadcasts.png"),
            plot_series(
                t,
                {"V(t)": disagreement(x, topology), "||xi(t)||": xi_norm(x, topology)},
                folder / "disagreement.png",
                "Disagreement",
                log=True,
            ),
        ]


RENDEZVOUS = _Rendezvous()
