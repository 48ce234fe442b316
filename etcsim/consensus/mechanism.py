"""The ``consensus`` model: ETC synchronisation of nonlinear agents on digraphs (thesis Ch. 2)."""

from __future__ import annotations

import dataclasses
import functools
from pathlib import Path
from typing import Literal

import numpy as np

from etcsim.analysis.figures import plot_components, plot_errors, plot_raster, plot_series
from etcsim.analysis.metrics import max_estimate_gap, signal_matrix, xi_norm
from etcsim.config import config, param
from etcsim.consensus.agent import ConsensusAgent, ConsensusNetwork
from etcsim.consensus.bounds import iet_lower_bound, tau1_corrected, ultimate_bounds
from etcsim.consensus.design import Design, DesignSpec, InfeasibleDesign, search, verify
from etcsim.consensus.graph import algebraic_connectivity
from etcsim.consensus.model import AgentModel, ExpressionTerm, Nonlinearity, SineTerm, ZeroTerm
from etcsim.engine.topology import Topology
from etcsim.expressions import compile_expression, probe_expression
from etcsim.mechanisms import RunTables
from etcsim.network import MessageSpec
from etcsim.triggers import ExpDecayThreshold, Threshold

__all__ = [
    "CONSENSUS",
    "ConsensusParams",
    "GainResult",
    "MatlabRand",
    "build_behaviours",
    "check_graphs",
    "common_metrics",
    "probe_nonlinearity",
    "resolve_gains",
]


@config
class MatlabRand:
    """Initial states scale_i * rand(n, 1) drawn in agent order from MATLAB's default stream.

    MATLAB's ``rng('default')`` is MT19937 seeded with 5489 (spec 02 §8.1.5); numpy's
    ``RandomState(seed).random_sample`` produces the same numbers.
    """

    seed: int = param(5489, doc="MT19937 seed (MATLAB default 5489)", ge=0)
    scales: tuple[float, ...] = param(doc="one scale per agent")

    def draw(self, n: int) -> np.ndarray:
        """The (N, n) initial states."""
        # A private legacy stream, not the global one: it reproduces MATLAB's default draws.
        stream = np.random.RandomState(self.seed)  # noqa: NPY002
        return np.array([s * stream.random_sample(n) for s in self.scales])


@config
class ConsensusParams:
    """Section ``consensus:`` of a scenario (spec 02)."""

    A: tuple[tuple[float, ...], ...] = param(doc="system matrix A (n x n) of (2.2)")
    B: tuple[tuple[float, ...], ...] = param(doc="input matrix B (n x m) of (2.2)")
    f: Nonlinearity = param(default_factory=ZeroTerm, doc="nonlinearity f(x, t)")
    lipschitz: float = param(0.0, doc="Lipschitz constant l of f (assumption A1)", ge=0.0)
    gains: DesignSpec = param(default_factory=DesignSpec, doc="gain design (Algorithm 2.2)")
    law: Literal["etc_a", "etc_b", "continuous", "periodic"] = param(
        "etc_a", doc="ETC with (2.23), ETC with (2.61), continuous (2.3), periodic broadcasts"
    )
    period: float = param(0.1, doc="broadcast period of the periodic law, in s", gt=0.0)
    threshold: Threshold = param(
        default_factory=lambda: ExpDecayThreshold(c0=1e-3, c1=5.0, c2=1.0),
        doc="trigger threshold h_i(t)",
    )
    initial_state: tuple[tuple[float, ...], ...] | None = param(
        None, doc="initial state of each agent, one row per agent"
    )
    initial_random: MatlabRand | None = param(
        None, doc="draw the initial states from MATLAB's default stream instead"
    )
    delay_compensation: bool = param(
        False, doc="propagate received states over the delay with the nominal model (§4.7)"
    )
    ubar_step: float = param(
        2e-4,
        doc="step for sup ||B u|| of the a-posteriori inter-event bound, in s (0: off)",
        ge=0.0,
    )

    def check(self) -> list[tuple[str, str]]:
        """Shapes, exactly one initial-state source, a Lipschitz constant covering f."""
        n = len(self.A)
        if any(len(row) != n for row in self.A):
            return [("A", f"expected a square matrix, found rows of {[len(r) for r in self.A]}")]
        if len(self.B) != n or len({len(row) for row in self.B}) != 1:
            return [("B", f"expected {n} rows of equal length")]
        if (self.initial_state is None) == (self.initial_random is None):
            return [("initial_state", "expected exactly one of initial_state, initial_random")]
        if self.initial_state is not None and any(len(x) != n for x in self.initial_state):
            return [("initial_state", f"expected rows of {n} entries")]
        if isinstance(self.f, SineTerm) and self.lipschitz < abs(self.f.gain):
            return [
                (
                    "lipschitz",
                    f"expected l >= |gain| = {abs(self.f.gain)} for the sine term, "
                    f"found {self.lipschitz}",
                )
            ]
        if self.gains.P is not None and (
            len(self.gains.P) != n or any(len(row) != n for row in self.gains.P)
        ):
            rows = [len(row) for row in self.gains.P]
            return [("gains.P", f"expected a {n} x {n} matrix (the size of A), found rows {rows}")]
        if isinstance(self.f, ExpressionTerm) and len(self.f.components) == n:
            names = _expression_names(n)
            for k, text in enumerate(self.f.components):
                try:
                    compile_expression(text, names)
                except ValueError as exc:
                    return [(f"f.components.{k}", str(exc))]
        try:
            AgentModel.from_spec(self.A, self.B, self.f, self.lipschitz)
        except ValueError as exc:
            return [("f", str(exc))]
        return []

    def initial(self) -> np.ndarray:
        """The (N, n) initial states."""
        if self.initial_state is not None:
            return np.array(self.initial_state, dtype=float)
        return self.initial_random.draw(len(self.A))


def _expression_names(n: int) -> list[str]:
    """Variables of the expressions of f: x1 .. xn, then t."""
    return [f"x{k + 1}" for k in range(n)] + ["t"]


def probe_nonlinearity(params: ConsensusParams, horizon: float) -> list[tuple[str, str]]:
    """An expression f is finite on the probe: every agent's initial state at t = 0,
    horizon / 2 and horizon (the run would otherwise fail in its solver, or at once)."""
    if not isinstance(params.f, ExpressionTerm):
        return []
    x0 = params.initial()
    times = np.array([0.0, 0.5 * horizon, horizon])
    n = x0.shape[1]
    points = {f"x{k + 1}": np.tile(x0[:, k], times.size) for k in range(n)}
    points["t"] = np.repeat(times, x0.shape[0])
    for k, text in enumerate(params.f.components):
        try:
            probe_expression(text, _expression_names(n), points)
        except ValueError as exc:
            return [(f"f.components.{k}", str(exc))]
    return []


class GainResult:
    """A verified design with its coupling gain c and the graph's a(L)."""

    def __init__(self, design: Design, c: float, a_l: float) -> None:
        self.design, self.c, self.a_l = design, c, a_l

    @property
    def gain(self) -> np.ndarray:
        """c K, shape (m, n)."""
        return self.c * self.design.K


def _bounds(params: ConsensusParams, topology: Topology, design: Design, c: float) -> dict:
    d = design
    return ultimate_bounds(
        topology,
        np.array(params.A),
        np.array(params.B),
        d.P,
        d.tau,
        d.mu,
        params.lipschitz,
        c,
        params.threshold.lower,
    )


@functools.lru_cache(maxsize=32)
def _resolve(params: ConsensusParams, adjacency: tuple) -> GainResult:
    topology = Topology(np.array(adjacency))
    A, B, spec = np.array(params.A), np.array(params.B), params.gains
    a_l = algebraic_connectivity(topology)
    if spec.mode == "reference":
        design = verify(A, B, np.array(spec.P), spec.tau, spec.mu or 1.0, params.lipschitz)
    else:

        def score(d: Design):
            c = d.tau / a_l
            if spec.objective == "min_c":
                return c
            r1 = _bounds(params, topology, d, c)["r1"]
            return None if spec.objective == "min_r1_c_max" and c > spec.c_max else r1

        design = search(A, B, params.lipschitz, spec, score)
    c_min = design.tau / a_l
    c = spec.c if spec.c is not None else c_min
    if c < c_min * (1 - 1e-12):
        raise InfeasibleDesign(f"gain design: c = {c} is below tau / a(L) = {c_min:.6g}")
    return GainResult(design, c, a_l)


def resolve_gains(params: ConsensusParams, topology: Topology) -> GainResult:
    """Algorithm 2.2 for this scenario (cached): verified (P, tau, mu), K, c and a(L)."""
    return _resolve(params, tuple(map(tuple, topology.adjacency)))


def check_graphs(scenario, n_agents: int, source: str) -> list[tuple[str, str]]:
    """Every graph of the scenario (initial and scheduled) has `n_agents` nodes and is strongly
    connected (assumption A2); `source` names where the agent count comes from."""
    graphs = [("graph", scenario.graph)] + [
        (f"topology_events.{k}.graph", ev.graph) for k, ev in enumerate(scenario.topology_events)
    ]
    for key, spec in graphs:
        topo = Topology.from_spec(spec)
        if topo.n != n_agents:
            return [(key, f"expected {n_agents} agents ({source}), found {topo.n}")]
        if not topo.is_strongly_connected():
            return [
                (key, "expected a strongly connected graph (assumption A2), found one that is not")
            ]
    return []


def build_behaviours(initial, model, gain, law, topology, topologies, **options):
    """One ConsensusAgent per node, or one ConsensusNetwork under continuous communication."""
    if law == "continuous":
        return [ConsensusNetwork(initial, topology.adjacency, model, gain)]
    union = sum(tp.adjacency > 0 for tp in topologies)
    out = []
    for i in range(topology.n):
        senders = np.flatnonzero(union[i])
        out.append(
            ConsensusAgent(
                i, initial, senders, topology.adjacency[i, senders], model, gain, law, **options
            )
        )
    return out


def common_metrics(scenario, run: RunTables, model: AgentModel, etc: bool) -> dict:
    """Metrics every consensus-type model reports (spec 02 §6, §4.7)."""
    topology, signals, estimates, reports = run.topology, run.signals, run.estimates, run.reports
    t, x = signal_matrix(signals, "x", topology.n)
    xi = xi_norm(x, topology)
    tail = t >= 0.8 * scenario.horizon
    out = {"xi_norm_final": float(xi[-1]), "xi_norm_max_tail": float(xi[tail].max())}
    if not etc:
        return out
    e = signals.column("e_norm").to_numpy()
    h = signals.column("h").to_numpy()
    out["error_excess_max"] = float(np.max(e - h))
    # spec 02 §4.7: the receiver-side mismatch ||xhat_j - xhat_ij||.
    out["max_receiver_error"] = max_estimate_gap(
        estimates, t, signal_matrix(signals, "xhat", topology.n)[1]
    )
    ratios = [
        (t1 - t0) / iet_lower_bound(h1, ubar, model.kappa)
        for rep in reports.values()
        for t0, t1, ubar, h1 in rep.get("intervals", ())
    ]
    out["iet_bound_ratio_min"] = float(min(ratios)) if ratios else None
    return out


class _Consensus:
    """The ``consensus`` mechanism (see `etcsim.mechanisms`)."""

    Params = ConsensusParams
    error_metric = "xi_norm_max_tail"  # the default error axis of sweep charts

    def tick_periods(self, scenario) -> dict[str, float]:
        """The periodic law's broadcast grid."""
        p = scenario.params
        return {"consensus.period": p.period} if p.law == "periodic" else {}

    def messages(self, scenario) -> dict[str, MessageSpec]:
        """``state``: the agent's state, n numbers (spec 07 §2.2); none with continuous law."""
        p = scenario.params
        if p.law == "continuous":
            return {}
        period = p.period if p.law == "periodic" else None
        return {"state": MessageSpec(len(p.A), period=period, refresh=True)}

    def check(self, scenario) -> list[tuple[str, str]]:
        """Graph strongly connected with N agents; ETC floor c_l > 0; a feasible design."""
        p = scenario.params
        errors = [(f"consensus.{k}", m) for k, m in probe_nonlinearity(p, scenario.horizon)]
        if errors:
            return errors
        n_agents = len(p.initial_state) if p.initial_state else len(p.initial_random.scales)
        errors = check_graphs(scenario, n_agents, "consensus initial states")
        if errors:
            return errors
        try:
            resolve_gains(p, Topology.from_spec(scenario.graph))
        except InfeasibleDesign as exc:
            return [("consensus.gains", str(exc).removeprefix("error: gain design: "))]
        return []

    def has_positions(self, scenario) -> bool:
        """Yes: an agent's state is its position (the continuous network sends no messages)."""
        return True

    def model(self, p: ConsensusParams) -> AgentModel:
        """The agent model of the scenario."""
        return AgentModel.from_spec(p.A, p.B, p.f, p.lipschitz)

    def behaviours(self, scenario, topology, topologies, seeds):
        """Agents with the resolved gains."""
        p = scenario.params
        gains = resolve_gains(p, topology)
        return build_behaviours(
            p.initial(),
            self.model(p),
            gains.gain,
            p.law,
            topology,
            topologies,
            threshold=p.threshold,
            period=p.period,
            monitoring=scenario.monitoring,
            delay_compensation=p.delay_compensation,
            ubar_step=p.ubar_step,
            record_estimates=scenario.output.estimates,
        )

    def design_report(self, scenario) -> dict:
        """K, c, a(L), r1, r2, the LMI margin and the corrected tau_1 of the scenario's design."""
        p = scenario.params
        topology = Topology.from_spec(scenario.graph)
        g = resolve_gains(p, topology)
        d = g.design
        bounds = _bounds(p, topology, d, g.c)
        x0 = p.initial()
        xi0 = float(np.linalg.norm(x0 - topology.left_eigenvector() @ x0))
        tau1 = tau1_corrected(
            topology,
            np.array(p.A),
            np.array(p.B),
            d.P,
            d.tau,
            d.mu,
            p.lipschitz,
            g.c,
            p.threshold.lower,
            p.threshold.upper,
            xi0,
        )
        return {
            "K": d.K.tolist(),
            "c": g.c,
            "a_L": g.a_l,
            "tau": d.tau,
            "mu": d.mu,
            "P": d.P.tolist(),
            "lmi_max_eig": d.lmi_max_eig,
            "r1": bounds["r1"],
            "r2": bounds["r2"],
            "r1_sqrt": bounds["r1_sqrt"],
            "r2_sqrt": bounds["r2_sqrt"],
            "tau1_corrected": tau1,
        }

    def info(self, scenario) -> dict:
        """What ``etcsim info`` prints: the design report."""
        return self.design_report(scenario)

    def metrics(self, scenario, run: RunTables) -> dict:
        """xi norms, bounds r1/r2, error confinement, receiver mismatch, §6.5 bound ratio."""
        p = scenario.params
        etc = p.law in ("etc_a", "etc_b")
        out = common_metrics(scenario, run, self.model(p), etc)
        report = self.design_report(scenario)
        out.update({k: report[k] for k in ("r1", "r2", "c", "a_L", "lmi_max_eig")})
        return out

    def companions(self, scenario) -> dict:
        """For Fig. 2.8: the same scenario under the other communication laws (continuous and
        both ETC laws), simulated by the caller of `figures`."""
        p = scenario.params
        return {
            law: dataclasses.replace(scenario, params=dataclasses.replace(p, law=law))
            for law in ("continuous", "etc_a", "etc_b")
            if law != p.law
        }

    def figures(self, scenario, run: RunTables, folder: Path, companions=None) -> list[Path]:
        """Figs. 2.6 (states), 2.7 (raster, ||e_i|| against h_i) and 2.8 (||xi|| with r1, r2),
        the latter beside the `companions` runs {law: RunTables} of `companions`."""
        topology, events, signals, records = run.topology, run.events, run.signals, run.records
        t, x = signal_matrix(signals, "x", topology.n)
        report = self.design_report(scenario)
        paths = [
            plot_components(t, x, folder / "states.png", "Synchronisation (Fig. 2.6)"),
            plot_raster(events, topology.n, scenario.horizon, folder / "broadcasts.png"),
        ]
        if "e_norm" in signals.column_names and "h" in signals.column_names:
            paths.append(plot_errors(signals, records, topology.n, folder / "errors.png"))
        curves = {f"{scenario.params.law} (this run)": xi_norm(x, topology)}
        for law, other in companions.items():
            curves[law] = xi_norm(signal_matrix(other.signals, "x", topology.n)[1], topology)
        lines = {"r1 (2.36)": report["r1"], "r2 (2.62)": report["r2"]}
        title = "Synchronisation error (Fig. 2.8)"
        paths.append(plot_series(t, curves, folder / "xi.png", title, log=True, lines=lines))
        return paths


CONSENSUS = _Consensus()
