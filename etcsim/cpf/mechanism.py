"""The ``cpf`` and ``coordination`` models: cooperative path following (thesis Ch. 3).

Both read the scenario section ``cpf:``. ``cpf`` simulates unicycles with the MPC path follower;
``coordination`` the ideal path-following model (3.19), for fast sweeps and the theorems'
exact setting.
"""

from __future__ import annotations

import logging
import math
from pathlib import Path
from typing import Literal

import numpy as np

from etcsim.analysis.figures import plot_raster
from etcsim.analysis.metrics import broadcast_times, max_estimate_gap, scalar_matrix
from etcsim.config import config, param
from etcsim.cpf import figures
from etcsim.cpf.agent import (
    CoordinationAgent,
    CpfCoordinationNetwork,
    CpfNetwork,
    CpfVehicle,
    EtcSettings,
)
from etcsim.cpf.coordination import (
    DesiredSpeed,
    condition_margins,
    min_inter_event_time,
    tau_min,
)
from etcsim.cpf.mpc import PathFollowerMpc, PathFollowerMpcSpec
from etcsim.cpf.paths import PathsSpec, build_paths, path_count, probe_paths
from etcsim.cpf.vehicle import VehicleCore
from etcsim.engine.network import network_report
from etcsim.engine.topology import Topology
from etcsim.expressions import probe_expression
from etcsim.mechanisms import RunTables
from etcsim.network import MessageSpec
from etcsim.triggers import ExpDecayThreshold, Threshold

__all__ = ["COORDINATION", "CPF", "CpfParams"]

log = logging.getLogger(__name__)


@config
class VehicleInit:
    """Initial pose and path parameter of one vehicle."""

    x: float = param(doc="initial x, in m")
    y: float = param(doc="initial y, in m")
    psi: float = param(0.0, doc="initial yaw, in rad")
    gamma: float = param(0.0, doc="initial path parameter")


@config
class VehicleSpec:
    """Unicycles (3.2) with input set (3.3), and their initial states."""

    u_min: float = param(0.2, doc="minimum surge speed u_min > 0, in m/s", gt=0.0)
    u_max: float = param(2.0, doc="maximum surge speed, in m/s", gt=0.0)
    r_max: float = param(0.2, doc="turn-rate bound, in rad/s", gt=0.0)
    initial: tuple[VehicleInit, ...] = param(doc="one initial state per vehicle")


@config
class CpfCoordinationSpec:
    """Correction speed (3.26): v_c = -k_c tanh(mu sum_j (z_i - zhat_ij))."""

    k_c: float = param(0.008, doc="coordination gain k_c, satisfying (3.24)", gt=0.0)
    tanh_gain: float = param(1.0, doc="tanh gain mu (1 = thesis (3.26))", gt=0.0)


@config
class CommSpec:
    """How neighbours learn each other's path parameter."""

    mode: Literal["etc", "continuous", "periodic"] = param(
        "etc", doc="event-triggered, continuous (oracle, Theorem 3.1) or periodic broadcasts"
    )
    period: float = param(1.0, doc="broadcast period of periodic communication, in s", gt=0.0)


@config
class LyapunovSpec:
    """Gains of the auxiliary law (3.45), satisfying (3.46)."""

    k1: tuple[float, ...] = param(doc="k1 per vehicle")
    k2: float = param(0.06, doc="k2", gt=0.0)
    k3: float = param(0.09, doc="k3", gt=0.0)


@config
class ChecksSpec:
    """What to do when Condition 3.1, (3.24), (3.44) or (3.46) fails."""

    on_violation: Literal["error", "warn"] = param("error", doc="refuse to run, or only warn")
    tolerance: float = param(1e-9, doc="relative tolerance of the margins", ge=0.0)


@config
class CpfParams:
    """Section ``cpf:`` of a scenario (spec 03)."""

    tick: float = param(0.2, doc="MPC sampling interval delta, in s", gt=0.0)
    v_d: float = param(0.02, doc="constant desired speed of the path parameters", gt=0.0)
    v_d_expression: str | None = param(
        None, doc="desired speed v_d(gamma) as an expression in gamma; replaces v_d"
    )
    v_d_lipschitz: float = param(0.0, doc="Lipschitz constant of v_d_expression", ge=0.0)
    vehicles: VehicleSpec = param(doc="vehicles")
    paths: PathsSpec = param(doc="one path per vehicle")
    coordination: CpfCoordinationSpec = param(default_factory=CpfCoordinationSpec, doc="(3.26)")
    comm: CommSpec = param(default_factory=CommSpec, doc="communication mode")
    threshold: Threshold = param(
        default_factory=lambda: ExpDecayThreshold(c0=0.005, c1=0.1, c2=0.2),
        doc="trigger threshold eta(t) = c0 + c1 exp(-c2 t) (Table 3.3: eps = c0)",
    )
    estimator_init: Literal["exact", "zero"] = param(
        "exact", doc="estimates start at the true initial parameters, or at 0 (author's code)"
    )
    delay_compensation: bool = param(True, doc="delay-compensated reset (3.36)")
    mpc: PathFollowerMpcSpec = param(default_factory=PathFollowerMpcSpec, doc="MPC path follower")
    lyapunov: LyapunovSpec = param(doc="auxiliary Lyapunov law")
    checks: ChecksSpec = param(default_factory=ChecksSpec, doc="solvability checks")


def _span(scenario) -> tuple[float, float]:
    """The range of gamma a mission can reach: start values, then at most v_max for T."""
    p = scenario.params
    g0 = [v.gamma for v in p.vehicles.initial]
    reach = (p.mpc.v_gamma_max + p.coordination.k_c) * scenario.horizon
    return min(g0) - reach - 1.0, max(g0) + reach + 1.0


def desired_speed(scenario) -> DesiredSpeed:
    """The scenario's v_d(gamma)."""
    p = scenario.params
    return DesiredSpeed(p.v_d, p.v_d_expression, p.v_d_lipschitz, _span(scenario))


def _margins(scenario) -> dict[str, float]:
    p = scenario.params
    paths = build_paths(p.paths)
    gammas = np.linspace(*_span(scenario), 2001)
    return condition_margins(
        paths,
        gammas,
        speed=desired_speed(scenario),
        k_c=p.coordination.k_c,
        u_min=p.vehicles.u_min,
        u_max=p.vehicles.u_max,
        r_max=p.vehicles.r_max,
        v_max=p.mpc.v_gamma_max,
        k1=p.lyapunov.k1,
        k2=p.lyapunov.k2,
        k3=p.lyapunov.k3,
    )


def _holds(margin: float, tolerance: float) -> bool:
    """Margin >= 0, up to the relative tolerance ``cpf.checks.tolerance``."""
    return margin >= 0 or margin >= -tolerance * max(1.0, -margin)


_CHECK_KEYS = {
    "C1.1": "cpf.v_d",
    "C1.2": "cpf.vehicles",
    "C1.3": "cpf.vehicles.r_max",
    "(3.24)": "cpf.coordination.k_c",
    "(3.44)": "cpf.mpc.v_gamma_max",
    "(3.46a)": "cpf.lyapunov.k1",
    "(3.46b)": "cpf.lyapunov.k2",
}


class _Cpf:
    """The ``cpf`` mechanism (full loop), and with ``full=False`` the ``coordination`` one."""

    Params = CpfParams
    section = "cpf"
    error_metric = "final_gamma_spread"  # the default error axis of sweep charts

    def __init__(self, full: bool) -> None:
        self.full = full

    def check(self, scenario) -> list[tuple[str, str]]:
        """Sizes, an undirected connected graph (A1.2) and the solvability conditions."""
        p = scenario.params
        n = len(p.vehicles.initial)
        if path_count(p.paths) != n:
            return [
                ("cpf.paths", f"expected {n} paths (one per vehicle), found {path_count(p.paths)}")
            ]
        if len(p.lyapunov.k1) != n:
            return [("cpf.lyapunov.k1", f"expected {n} values, found {len(p.lyapunov.k1)}")]
        gammas = np.linspace(*_span(scenario), 2001)
        for key, message in probe_paths(p.paths, gammas):
            return [(f"cpf.paths.{key}".rstrip("."), message)]
        if p.v_d_expression is not None:
            lo, hi = _span(scenario)
            try:
                # The grid on which DesiredSpeed tabulates z(gamma).
                grid = np.linspace(min(lo, 0.0), max(hi, 0.0), 4001)
                probe_expression(p.v_d_expression, ["gamma"], {"gamma": grid})
                speed = desired_speed(scenario)
            except ValueError as exc:
                return [("cpf.v_d_expression", str(exc))]
            if speed.v_min <= 0:
                return [
                    (
                        "cpf.v_d_expression",
                        f"expected v_d(gamma) > 0 over the mission range "
                        f"(C1.1), found min {speed.v_min:.3g}",
                    )
                ]
        if scenario.topology_events:
            return [("topology_events", "expected none: Chapter 3 assumes a fixed graph (A1.2)")]
        topo = Topology.from_spec(scenario.graph)
        if topo.n != n:
            return [("graph", f"expected {n} vehicles (cpf.vehicles.initial), found {topo.n}")]
        if not np.array_equal(topo.adjacency > 0, topo.adjacency.T > 0):
            return [("graph", "expected an undirected graph (Chapter 3), found a directed one")]
        if not topo.is_strongly_connected():
            return [("graph", "expected a connected graph, found a disconnected one")]
        if p.vehicles.u_min >= p.vehicles.u_max:
            return [("cpf.vehicles.u_max", f"expected u_max > u_min = {p.vehicles.u_min}")]
        for name, margin in _margins(scenario).items():
            if not _holds(margin, p.checks.tolerance):
                key = _CHECK_KEYS[name.split()[0]]
                message = f"expected condition {name} to hold, found it violated by {-margin:.3g}"
                if p.checks.on_violation == "error":
                    return [(key, message)]
                log.warning("%s: %s", key, message)
        return []

    def has_positions(self, scenario) -> bool:
        """Vehicles have positions (their continuous network sends no messages); ideal path
        following has none."""
        return self.full

    def tick_periods(self, scenario) -> dict[str, float]:
        """MPC ticks (full loop) and periodic broadcasts."""
        p = scenario.params
        periods = {"cpf.tick": p.tick} if self.full else {}
        if p.comm.mode == "periodic":
            periods["cpf.comm.period"] = p.comm.period
        return periods

    def messages(self, scenario) -> dict[str, MessageSpec]:
        """``gamma``: one number, the stamp in the header (spec 07 §2.2); none with the
        continuous oracle."""
        comm = scenario.params.comm
        if comm.mode == "continuous":
            return {}
        period = comm.period if comm.mode == "periodic" else None
        return {"gamma": MessageSpec(1, period=period, refresh=True)}

    def sampling_period(self, scenario) -> float:
        """Sampled monitoring checks the trigger once per MPC tick (Algorithm 3.1)."""
        return scenario.params.tick

    def info(self, scenario) -> dict[str, dict]:
        """The solvability checks of spec 03 §2: each condition's margin and whether it holds."""
        tolerance = scenario.params.checks.tolerance
        report: dict[str, dict] = {
            name: {"margin": margin, "holds": _holds(margin, tolerance)}
            for name, margin in _margins(scenario).items()
        }
        if scenario.channel.network:
            report["network"] = self._network(scenario)
        return report

    def _network(self, scenario) -> dict:
        """The ``network`` block of spec 07 §11.2 with ``theorem_3_3``: its conditions beyond
        Theorem 3.1's are a finite age bound (TDMA, ``newest_per_kind``, the guard rule), no
        loss model and every pair of vehicles within ``range_max`` at t = 0."""
        channel = scenario.channel
        topology = Topology.from_spec(scenario.graph)
        senders = [i for i in range(topology.n) if len(topology.out_neighbours(i))]
        block = network_report(channel, self.messages(scenario), senders)
        reasons = []
        bound = block["delay_bound"]
        if bound is None or not math.isfinite(bound):
            reasons.append(
                "delays unbounded: the ISS bound has no finite input"
                if bound is not None
                else "no finite age bound (TDMA with newest_per_kind and the guard rule)"
            )
        if channel.loss.model != "none" or any(ln.loss is not None for ln in channel.links):
            reasons.append("a loss model: Theorem 3.3 assumes no losses")
        if block.get("guard_ok") is False:
            reasons.append("guard < tau_max: transmissions may collide")
        range_max = channel.phy.range_max
        if self.full and range_max is not None:
            xy = np.array([(v.x, v.y) for v in scenario.params.vehicles.initial])
            spread = float(np.max(np.linalg.norm(xy[:, None] - xy[None], axis=-1)))
            if spread > range_max:
                reasons.append(f"vehicles {spread:.4g} m apart at t = 0 > range_max {range_max:g}")
        block["theorem_3_3"] = {"holds": not reasons, "reasons": reasons}
        block["lemma_3_2"] = self._lemma_3_2(scenario, block)
        return block

    def _lemma_3_2(self, scenario, block: dict) -> dict:
        r"""Lemma 3.2's receiver-error bound (3.37) with the MAC's age bound as
        :math:`\bar\Delta` (spec 07 §11.2): the rate factor ``b`` (:math:`v_{d,\max} -
        v_{d,\min} + k_{\max}` for ``coordination``, :math:`v_{\max} + v_{d,\max}` for the
        full loop, spec 03 §3.4), ``bound`` :math:`\bar\eta + b\bar\Delta` with
        :math:`\bar\eta = \sup_{[0, t_{end}]}\eta`, the window version ``bound_final``
        :math:`\eta(\max(t_{end} - \bar\Delta, 0)) + b\bar\Delta` and the per-vehicle
        ``sigma`` (3.38); None where an age bound is undefined."""
        p = scenario.params
        speed = desired_speed(scenario)
        if self.full:
            b = p.mpc.v_gamma_max + speed.v_max
        else:
            b = speed.v_max - speed.v_min + p.coordination.k_c
        eta_bar = p.threshold.upper

        def bound(delay: float | None, eta: float = eta_bar) -> float | None:
            return None if delay is None else eta + b * delay

        delay = block["delay_bound"]
        final = None
        if delay is not None:
            final = bound(delay, float(p.threshold(max(scenario.horizon - delay, 0.0))))
        sigma = {i: bound(row.get("delay_bound", delay)) for i, row in block["agents"].items()}
        return {"b": b, "bound": bound(delay), "bound_final": final, "sigma": sigma}

    def behaviours(self, scenario, topology, topologies, seeds):
        """Vehicles (or coordination agents), each with its own solver built here, in the worker."""
        p = scenario.params
        gamma0 = np.array([v.gamma for v in p.vehicles.initial])
        c = p.coordination
        speed = desired_speed(scenario)
        etc = EtcSettings(
            comm=p.comm,
            speed=speed,
            threshold=p.threshold,
            monitoring=scenario.monitoring,
            init=p.estimator_init,
            compensation=p.delay_compensation,
            record_estimates=scenario.output.estimates,
        )
        links = [
            (topology.in_neighbours(i), topology.adjacency[i, topology.in_neighbours(i)])
            for i in range(topology.n)
        ]
        if not self.full:
            if p.comm.mode == "continuous":
                return [
                    CpfCoordinationNetwork(gamma0, topology.adjacency, speed, c.k_c, c.tanh_gain)
                ]
            return [
                CoordinationAgent(i, gamma0, nb, w, k_c=c.k_c, mu=c.tanh_gain, etc=etc)
                for i, (nb, w) in enumerate(links)
            ]
        paths = build_paths(p.paths)
        limits = {"u_min": p.vehicles.u_min, "u_max": p.vehicles.u_max, "r_max": p.vehicles.r_max}
        coord = {"speed": speed, "k_c": c.k_c, "mu": c.tanh_gain}
        cores = []
        for i, (_, w) in enumerate(links):
            gains = (p.lyapunov.k1[i], p.lyapunov.k2, p.lyapunov.k3)
            mpc = PathFollowerMpc(
                paths[i], p.tick, p.mpc, p.vehicles.r_max, gains, speed, c.k_c, c.tanh_gain, w
            ).build()
            cores.append(VehicleCore(i, paths[i], mpc, limits, gains, coord))
        poses = [(v.x, v.y, v.psi) for v in p.vehicles.initial]
        if p.comm.mode == "continuous":
            return [CpfNetwork(cores, poses, gamma0, topology.adjacency, p.tick)]
        return [
            CpfVehicle(core, poses[i], gamma0, *links[i], tick=p.tick, etc=etc)
            for i, core in enumerate(cores)
        ]

    def metrics(self, scenario, run: RunTables) -> dict:
        """Coordination, estimation, input and MPC metrics (spec 03 §8.2 outputs)."""
        topology, events, signals, reports, estimates = (
            run.topology,
            run.events,
            run.signals,
            run.reports,
            run.estimates,
        )
        p = scenario.params
        speed = desired_speed(scenario)
        t, gamma = scalar_matrix(signals, "gamma", topology.n)
        spread = gamma.max(axis=1) - gamma.min(axis=1)
        z = speed.z(gamma)
        xi = np.linalg.norm(z - z.mean(axis=1, keepdims=True), axis=1)
        out = {
            "final_gamma_spread": float(spread[-1]),
            "max_gamma_spread": float(spread.max()),
            "final_xi_norm": float(xi[-1]),
            "iae_xi": float(np.trapezoid(xi, t)),
            "outside_theory": scenario.channel.loss.model != "none"
            or any(ln.loss is not None for ln in scenario.channel.links),
        }
        if p.comm.mode != "continuous":
            # |gamma_j - gammahat_ij| against the sender's true parameter.
            out["max_receiver_error"] = max_estimate_gap(estimates, t, gamma[..., None])
        if p.comm.mode == "etc":
            err = signals.column("gamma_err").to_numpy()
            eta = signals.column("eta").to_numpy()
            out["gamma_error_excess_max"] = float(np.max(err - eta))
            out["iet_bound_ratio_min"] = _iet_ratio(events, topology, p, speed, self.full)
        kinds = events.column("kind").to_numpy(zero_copy_only=False)
        sent = events.column("t").to_numpy()[kinds == "broadcast"]
        out["last_broadcast_t"] = float(sent.max()) if sent.size else None
        if self.full:
            out.update(_mpc_metrics(signals, topology, reports))
        return out

    def figures(self, scenario, run: RunTables, folder: Path, companions=None) -> list[Path]:
        """Trajectories, inputs, V, gammas, broadcasts and estimation errors (spec 03 §7.5)."""
        topology, events, signals, records = run.topology, run.events, run.signals, run.records
        p = scenario.params
        paths = build_paths(p.paths) if self.full else None
        out = figures.draw(scenario, topology, signals, records, folder, paths)
        out.append(plot_raster(events, topology.n, scenario.horizon, folder / "broadcasts.png"))
        return out


def _iet_ratio(events, topology, p, speed, full: bool) -> float | None:
    """min over every inter-event interval (the first from t = 0) of IET / its §3.6 bound.

    The bound is tau*(t_k), the root of b tau = eta(t_k + tau), for a constant v_d; the
    Gronwall bound ln(1 + L eps / b) / L for a varying one. b = v_max + v_d,max in the full loop
    and k_c for ideal path following.
    """
    b = p.mpc.v_gamma_max + speed.v_max if full else p.coordination.k_c
    ratios = []
    for sent in broadcast_times(events, topology.n):
        times = sent.tolist()
        if not times:
            continue
        starts = [0.0, *times[:-1]] if p.estimator_init == "exact" else times[:-1]
        ends = times if p.estimator_init == "exact" else times[1:]
        for t0, t1 in zip(starts, ends, strict=True):
            if speed.constant is not None:
                bound = min_inter_event_time(b, p.threshold, t0)
            else:
                bound = tau_min(b, speed.lipschitz, p.threshold.lower)
            ratios.append((t1 - t0) / bound)
    return float(min(ratios)) if ratios else None


def _mpc_metrics(signals, topology, reports) -> dict:
    ticks = [row for rep in reports.values() for row in rep.get("ticks", ())]
    solve_ms = np.array([row[2] for row in ticks])
    _, V = scalar_matrix(signals, "V", topology.n)
    u = signals.column("u").to_numpy()
    return {
        "mpc_failures": int(sum(not row[3] for row in ticks)),
        "mpc_solves": len(ticks),
        "mpc_solve_ms_median": float(np.median(solve_ms)),
        "mpc_solve_ms_p95": float(np.percentile(solve_ms, 95)),
        "contractive_residual_max": float(max(row[4] for row in ticks)),
        "V_final_ratio_max": float(np.max(V[-1] / np.maximum(V[0], 1e-300))),
        "u_min_seen": float(u.min()),
        "u_max_seen": float(u.max()),
        "r_abs_max": float(np.abs(signals.column("r").to_numpy()).max()),
        "v_gamma_abs_max": float(np.abs(signals.column("v_gamma").to_numpy()).max()),
    }


CPF = _Cpf(full=True)
COORDINATION = _Cpf(full=False)
