"""The ``double_integrator`` mechanism: its scenario section, checks, behaviours and outputs.

What etcsim asks of a mechanism is written in ``etcsim.mechanisms``; this module is one, found by
etcsim through the entry point ``double_integrator`` of the group ``etcsim.mechanisms``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

import numpy as np

from etcsim.analysis.figures import plot_components, plot_raster, plot_series
from etcsim.analysis.metrics import signal_matrix, xi_norm
from etcsim.config import config, param
from etcsim.engine import Topology
from etcsim.mechanisms import RunTables
from etcsim_double_integrator.agent import DoubleIntegratorAgent

__all__ = ["DOUBLE_INTEGRATOR", "DoubleIntegratorParams", "RelativeThreshold", "closed_loop_poles"]


@config
class RelativeThreshold:
    """The threshold sigma ||z_i|| + eps of the trigger ||xhat_i - x_i|| >= sigma ||z_i|| + eps."""

    sigma: float = param(
        0.05, doc="relative part sigma, times the local disagreement ||z_i||", ge=0.0
    )
    eps: float = param(0.01, doc="absolute part eps, in state units", gt=0.0)


@config
class DoubleIntegratorParams:
    """Section ``double_integrator:`` of a scenario."""

    initial_positions: tuple[tuple[float, ...], ...] = param(
        doc="initial position p_i(0) of each agent, one row of 1 or 2 entries per agent"
    )
    initial_velocities: tuple[tuple[float, ...], ...] | None = param(
        None, doc="initial velocity v_i(0) of each agent, rows like the positions (default 0)"
    )
    kp: float = param(1.0, doc="position gain k_p of the law", gt=0.0)
    kv: float = param(1.5, doc="velocity gain k_v of the law", gt=0.0)
    communication: Literal["etc", "periodic"] = param(
        "etc", doc="event-triggered or periodic broadcasts"
    )
    period: float = param(0.1, doc="broadcast period of periodic communication, in s", gt=0.0)
    threshold: RelativeThreshold = param(
        default_factory=RelativeThreshold, doc="trigger threshold (etc)"
    )

    def check(self) -> list[tuple[str, str]]:
        """Cross-field checks: positions of dimension 1 or 2, velocities of the same shape."""
        dims = {len(p) for p in self.initial_positions}
        if len(dims) != 1 or not dims <= {1, 2}:
            return [("initial_positions", f"expected rows of 1 or 2 entries, found {dims}")]
        v = self.initial_velocities
        if v is not None and np.shape(v) != np.shape(self.initial_positions):
            shape = np.shape(self.initial_positions)
            return [("initial_velocities", f"expected shape {shape}, found {np.shape(v)}")]
        return []

    def initial(self) -> np.ndarray:
        """The (N, 2d) initial states, positions then velocities."""
        p = np.array(self.initial_positions, dtype=float)
        v = np.zeros_like(p) if self.initial_velocities is None else self.initial_velocities
        return np.hstack([p, np.array(v, dtype=float)])


def closed_loop_poles(laplacian: np.ndarray, kp: float, kv: float) -> np.ndarray:
    """Roots of s^2 + k_v lambda s + k_p lambda for every eigenvalue lambda of L but the zero one.

    With continuous communication the network reaches consensus exactly when the graph has a
    directed spanning tree and these roots have negative real parts (Ren and Atkins 2007).

    Parameters
    ----------
    laplacian : ndarray, shape (N, N)
        The graph Laplacian L.
    kp, kv : float
        The gains of the law.
    """
    lam = np.linalg.eigvals(laplacian)
    lam = lam[np.argsort(np.abs(lam))][1:].astype(complex)
    root = np.sqrt((kv * lam) ** 2 - 4 * kp * lam)
    return np.concatenate([(-kv * lam + root) / 2, (-kv * lam - root) / 2])


class _DoubleIntegrator:
    """The ``double_integrator`` mechanism (the contract of ``etcsim.mechanisms``)."""

    Params = DoubleIntegratorParams
    error_metric = "xi_norm_max_tail"  # the default error axis of sweep charts

    def check(self, scenario) -> list[tuple[str, str]]:
        """N agents on a strongly connected graph, stable poles, no topology changes or ZOH."""
        p = scenario.params
        topology = Topology.from_spec(scenario.graph)
        n = len(p.initial_positions)
        if topology.n != n:
            return [("graph", f"expected {n} agents (double_integrator), found {topology.n}")]
        if not topology.is_strongly_connected():
            return [("graph", "expected a strongly connected graph, found one that is not")]
        worst = float(closed_loop_poles(topology.laplacian(), p.kp, p.kv).real.max())
        if worst >= 0:
            return [("double_integrator.kv", f"expected stable poles, found Re s = {worst:.3g}")]
        if scenario.topology_events:
            return [("topology_events", "expected none (fixed weights), found some")]
        if scenario.monitoring.zoh_control:
            return [("monitoring.zoh_control", "expected false (not modelled), found true")]
        return []

    def has_positions(self, scenario) -> bool:
        """Yes: p_i."""
        return True

    def behaviours(self, scenario, topology, topologies, seeds):
        """One `DoubleIntegratorAgent` per node."""
        p = scenario.params
        initial = p.initial()
        return [
            DoubleIntegratorAgent(
                i,
                initial,
                topology.in_neighbours(i),
                topology.adjacency[i, topology.in_neighbours(i)],
                kp=p.kp,
                kv=p.kv,
                communication=p.communication,
                sigma=p.threshold.sigma,
                eps=p.threshold.eps,
                period=p.period,
                monitoring=scenario.monitoring,
            )
            for i in range(topology.n)
        ]

    def metrics(self, scenario, run: RunTables) -> dict:
        """||xi|| of the state (p, v), final and over the last 20 %; the spread of positions."""
        topology, signals = run.topology, run.signals
        t, x = signal_matrix(signals, "x", topology.n)
        xi = xi_norm(x, topology)
        d = x.shape[2] // 2
        p = x[-1, :, :d]
        spread = np.linalg.norm(p[:, None, :] - p[None, :, :], axis=-1).max()
        out = {
            "xi_norm_final": float(xi[-1]),
            "xi_norm_max_tail": float(xi[t >= 0.8 * scenario.horizon].max()),
            "position_spread_final": float(spread),
        }
        if scenario.params.communication == "etc":
            e, h = (signals.column(c).to_numpy() for c in ("e_norm", "h"))
            out["error_excess_max"] = float(np.max(e - h))
        return out

    def figures(self, scenario, run: RunTables, folder: Path, companions=None) -> list[Path]:
        """States, the broadcast raster and ||xi(t)||."""
        topology, events, signals = run.topology, run.events, run.signals
        t, x = signal_matrix(signals, "x", topology.n)
        return [
            plot_components(t, x, folder / "states.png", "Positions, then velocities"),
            plot_raster(events, topology.n, scenario.horizon, folder / "broadcasts.png"),
            plot_series(
                t, {"||xi(t)||": xi_norm(x, topology)}, folder / "xi.png", "Disagreement", log=True
            ),
        ]


DOUBLE_INTEGRATOR = _DoubleIntegrator()
