"""The ``slap`` model: range-based simultaneous localisation and pursuit with a fusion centre
(thesis Ch. 5, spec 05 §5-§6).

Section ``slap:`` of a scenario. p trackers and one fusion centre (the last agent) on a star
graph; q targets drifting in the field of Table 5.1, exogenous to the run. Every T_s the
trackers report their ranges, the centre estimates each target with its EKF (model ``A``: known
velocity, or ``B``: constant velocity), solves the MPC of Definition 5.1 and sends each tracker
its plan (`etcsim.slap.agent`).

Metrics (names fixed; PosErr and VelErr are sums over targets (5.60), A21; the tail is
[``report.tail_start``, horizon]): ``pos_err_mean_tail``, ``pos_err_t100`` (at
``report.t_check``), ``vel_err_mean_tail``, ``vel_err_t100`` (model B; None for A, whose
velocity is known), ``max_distance`` and ``distance_violations`` (d^[i,a](t_k) >= r* at the
samples, S2), ``constraint_violation_max`` (the largest excess of v, r, a_v, a_r over their
bounds on the output grid and at every command, S1), ``mean_speed`` and ``mean_abs_r`` (tail,
over trackers), ``gamma_same_sign_fraction`` and ``revolutions`` (the relative bearing of tracker
1 to target 1 at the samples of [``report.encircle_start``, horizon], S4), ``beta_dev_mean_deg``
(mean |beta - 90 deg| over the tail and the targets, two trackers, S5), ``logdet_gap_max``
(|ln det P-hat^-1 - ln det I| of the realised Bayesian FIM at the last step, max over targets,
S7), ``mpc_solves``, ``mpc_failures``, ``mpc_solve_ms_median``, ``mpc_solve_ms_p95``,
``late_reports``, ``lost_reports``, ``late_commands``, ``lost_commands``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Literal

import numpy as np

from etcsim.analysis.metrics import scalar_matrix, signal_matrix
from etcsim.config import config, param
from etcsim.engine.topology import Topology
from etcsim.estimation.covariances import Covariance, check_covariance, covariance_matrix
from etcsim.estimation.fim import (
    bound_a,
    bound_b,
    depth_ratio,
    geometry_residual_a,
    geometry_residual_b,
)
from etcsim.estimation.gaussian import Estimate
from etcsim.estimation.gaussian_sum import GaussianSumFilter
from etcsim.estimation.range_array import RangeArrayEKF
from etcsim.estimation.ranges import slant_range
from etcsim.mechanisms import RunTables
from etcsim.network import MessageSpec
from etcsim.slap.agent import FusionCentre, Pursuit, SlapTracker
from etcsim.slap.mpc import SlapMpc, SlapMpcSpec, check_floor
from etcsim.slap.targets import DriftingTarget
from etcsim.slap.tracker import TrackerLimits

__all__ = ["SLAP", "SlapParams", "gaussian_sum"]

FAR = 1.0e7
"""Largest coordinate, depth or length, m (ten thousand km): beyond it ranges, their squares
and the information 1 / d^2 lose their meaning long before they overflow."""


@config
class TrackerSpec:
    """One tracker (Table 5.1, spec 05 §6)."""

    state: tuple[float, float, float, float, float] = param(
        doc="initial state [x, y, chi, v, r] (m, m, rad, m/s, rad/s)"
    )
    depth: float = param(0.0, doc="its constant depth, m", ge=-FAR, le=FAR)


@config
class TargetSpec:
    """One target: its truth in the field and the EKF's prior (Tables 5.1, 5.2)."""

    start: tuple[float, float] = param(doc="true q(0), m")
    depth: float = param(0.0, doc="its constant depth, m", ge=-FAR, le=FAR)
    prior: tuple[float, ...] = param(doc="prior mean: q (model A) or (q, q') (model B)")
    prior_cov: Covariance = param(doc="prior covariance: its diagonal, or the matrix")


@config
class FieldSpec:
    """The targets' velocity field u(q) = [a + b cos(k x), a + b sin(k x)] (Table 5.1)."""

    a: float = param(0.2, doc="mean speed per axis a, m/s", le=1.0e3)
    b: float = param(0.1, doc="amplitude b, m/s (|b| < a)")
    k: float = param(0.1, doc="spatial frequency k, 1/m")


@config
class GaussianSumSpec:
    """A Gaussian-sum start of each target's EKF (beyond the thesis; see
    `etcsim.estimation.gaussian_sum`): at its first range the density is split on a
    Gauss-Hermite grid of its position, one EKF per component, weighted by the innovation
    likelihoods; the leading component is the estimate."""

    points: int = param(
        1,
        doc="Gauss-Hermite nodes per principal axis of the position (1: the plain EKF)",
        ge=1,
        le=10,
    )
    scale: float = param(
        0.5, doc="each component's standard deviation over the prior's, in (0, 1)", gt=0.0
    )
    prune: float = param(1.0e-6, doc="components of smaller weight are dropped", ge=0.0)
    merge: float = param(
        4.0, doc="squared Mahalanobis distance within which components merge", ge=0.0
    )
    window: float | None = param(
        None,
        doc="s after the split when the leading component alone goes on (omitted: once one is "
        "left)",
        ge=0.0,
    )

    def check(self) -> list[tuple[str, str]]:
        """A scale in (0, 1) and a prune threshold below 1."""
        if self.points > 1 and not self.scale < 1.0:
            return [("scale", f"expected a value in (0, 1), found {self.scale}")]
        if not self.prune < 1.0:
            return [("prune", f"expected a value in [0, 1), found {self.prune}")]
        return []


@config
class EkfSpec:
    """The EKF's process noise (spec 05 §5.2 ASSUMPTION) and its optional Gaussian-sum start."""

    q_a: float = param(1.0e-4, doc="model A: Q_A = q_a I per step, m^2", gt=0.0, le=1.0e12)
    q_tilde: float = param(
        1.0e-5, doc="model B: white-noise acceleration density, m^2/s^3", gt=0.0, le=1.0e12
    )
    gaussian_sum: GaussianSumSpec = param(
        default_factory=GaussianSumSpec,
        doc="a Gaussian sum of EKFs from the first range, for the mirror ambiguity of ranges",
    )


@config
class SlapReportSpec:
    """The metrics' windows (spec 05 §7.2)."""

    tail_start: float = param(200.0, doc="start of the tail window, s", ge=0.0)
    t_check: float = param(100.0, doc="the instant of pos_err_t100 and vel_err_t100, s", ge=0.0)
    encircle_start: float = param(100.0, doc="start of the encircling window (S4), s", ge=0.0)


@config
class SlapParams:
    """Section ``slap:`` of a scenario (spec 05)."""

    target_model: Literal["A", "B"] = param(
        "A", doc="target model: A (known velocity) or B (constant velocity, estimated)"
    )
    period: float = param(2.0, doc="T_s of ranges and MPC steps, s", gt=0.0)
    sigma: float = param(0.5, doc="range noise standard deviation, m", gt=0.0, le=1.0e6)
    r_star: float = param(100.0, doc="pursuit radius r*, m", gt=0.0, le=FAR)
    d_max: float = param(100.0, doc="largest measurable range, m (spec 05 A9)", gt=0.0, le=FAR)
    deadline: float | None = param(
        None, doc="the reports' deadline after t_k, in (0, T_s), s (omitted: T_s / 2)"
    )
    compute_time: float = param(0.0, doc="the fusion centre's time to plan, s", ge=0.0)
    centre: tuple[float, float] = param((0.0, 0.0), doc="the fusion centre's position, m")
    kappa: float = param(1.0, doc="scale of the ellipse size lambda (spec 05 A5)", gt=0.0, le=1.0e6)
    limits: TrackerLimits = param(default_factory=TrackerLimits, doc="tracker bounds (5.5)")
    mpc: SlapMpcSpec = param(default_factory=SlapMpcSpec, doc="the OCP (Definition 5.1)")
    ekf: EkfSpec = param(default_factory=EkfSpec, doc="the EKF (spec 05 §5.2)")
    field: FieldSpec = param(default_factory=FieldSpec, doc="the targets' velocity field")
    trackers: tuple[TrackerSpec, ...] = param(doc="the trackers")
    targets: tuple[TargetSpec, ...] = param(doc="the targets")
    report: SlapReportSpec = param(default_factory=SlapReportSpec, doc="metric windows")

    def check(self) -> list[tuple[str, str]]:
        """Bounds, a tracker and a target at least, coordinates within `FAR`, priors, the
        deadline and a target in range of every tracker at t = 0."""
        for key in ("trackers", "targets"):
            if not getattr(self, key):
                return [(key, f"expected at least one of the {key}, found none")]
        for key, message in self.limits.check():
            return [(f"limits.{key}", message)]
        for key, message in [*self.mpc.check(), *check_floor(self.mpc, self.limits)]:
            return [(f"mpc.{key}", message)]
        if not abs(self.field.b) < self.field.a or self.field.k == 0.0:
            return [("field", "expected a > |b| and k != 0 (the targets never stop)")]
        if not abs(self.field.k) <= 1.0e3:
            return [("field.k", f"expected |k| <= 1000 1/m, found {self.field.k:g}")]
        coordinates = [("centre", self.centre)]
        coordinates += [(f"trackers.{i}.state", tr.state) for i, tr in enumerate(self.trackers)]
        for a, target in enumerate(self.targets):
            coordinates += [(f"targets.{a}.start", target.start)]
            coordinates += [(f"targets.{a}.prior", target.prior)]
        for key, values in coordinates:
            if max(abs(v) for v in values) > FAR:
                return [(key, f"expected every value within +-{FAR:g}, found {list(values)}")]
        if self.deadline is not None and not 0.0 < self.deadline < self.period:
            return [
                ("deadline", f"expected a value in (0, {self.period:g}) s, found {self.deadline}")
            ]
        n = 2 if self.target_model == "A" else 4
        for a, target in enumerate(self.targets):
            if len(target.prior) != n:
                found = len(target.prior)
                return [
                    (
                        f"targets.{a}.prior",
                        f"expected {n} numbers (model {self.target_model}), found {found}",
                    )
                ]
            errors = check_covariance(f"targets.{a}.prior_cov", target.prior_cov, n, definite=True)
            if errors:
                return errors
        for i, tracker in enumerate(self.trackers):
            ranges = [
                float(slant_range(tracker.state[:2], t.start, tracker.depth - t.depth))
                for t in self.targets
            ]
            if min(ranges) > self.d_max:
                return [
                    (
                        f"trackers.{i}.state",
                        f"expected a target within d_max = {self.d_max:g} m at t = 0, found the "
                        f"nearest at {min(ranges):.4g} m",
                    )
                ]
        return []

    @property
    def depth_offsets(self) -> np.ndarray:
        """dz[i, alpha] = tracker depth - target depth."""
        return np.array([[tr.depth - t.depth for t in self.targets] for tr in self.trackers])

    def target_paths(self) -> tuple[DriftingTarget, ...]:
        """The targets' true paths."""
        f = self.field
        return tuple(DriftingTarget(tuple(t.start), f.a, f.b, f.k) for t in self.targets)


class _Slap:
    """The ``slap`` mechanism (see `etcsim.mechanisms`)."""

    Params = SlapParams
    error_metric = "pos_err_mean_tail"
    message_metric = "broadcasts"

    def check(self, scenario) -> list[tuple[str, str]]:
        """A star graph with the fusion centre last, no topology events, windows inside, a
        period within the horizon, the OCP's work within ``slap.mpc.max_work`` and windows that
        hold the samples their metrics read."""
        p = scenario.params
        if scenario.topology_events:
            return [("topology_events", "expected none: Chapter 5 assumes a fixed star graph")]
        topo = Topology.from_spec(scenario.graph)
        n = len(p.trackers)
        if topo.n != n + 1:
            trackers = f"{n} tracker{'s' if n > 1 else ''}"
            return [("graph", f"expected {n + 1} agents ({trackers} and the fusion centre)")]
        star = np.zeros((n + 1, n + 1))
        star[n, :n] = star[:n, n] = 1.0
        if not np.array_equal(topo.adjacency > 0, star > 0):
            return [
                (
                    "graph",
                    f"expected a star: each tracker linked both ways to agent {n + 1} only "
                    "(the fusion centre)",
                )
            ]
        for key in ("tail_start", "t_check", "encircle_start"):
            if getattr(p.report, key) > scenario.horizon:
                return [
                    (f"slap.report.{key}", f"expected at most the horizon {scenario.horizon:g}")
                ]
        if p.period > scenario.horizon:
            return [
                (
                    "slap.period",
                    f"expected at most the horizon {scenario.horizon:g} s (no MPC step after "
                    f"the first), found {p.period:g}",
                )
            ]
        if scenario.horizon / p.period > scenario.solver.max_ticks:
            return []  # the loader's tick check refuses this period
        return _work_check(scenario) or _window_check(scenario)

    def has_positions(self, scenario) -> bool:
        """Trackers and centre have positions."""
        return True

    def tick_periods(self, scenario) -> dict[str, float]:
        """The sampling grid."""
        return {"slap.period": scenario.params.period}

    def messages(self, scenario) -> dict[str, MessageSpec]:
        """``report`` from each tracker (its state and M ranges, the step from the stamp) and
        ``command`` from the fusion centre to each tracker (the step k and a plan of N steps),
        both every T_s (spec 07 §2.2)."""
        p = scenario.params
        n = len(p.trackers)
        return {
            "report": MessageSpec(5 + len(p.targets), senders=tuple(range(n)), period=p.period),
            "command": MessageSpec(1 + 2 * p.mpc.steps, senders=(n,), keys=n, period=p.period),
        }

    def behaviours(self, scenario, topology, topologies, seeds):
        """The trackers, then the fusion centre with its EKF and its OCP built here."""
        p = scenario.params
        targets = p.target_paths()
        pursuit = Pursuit(p.period, p.mpc.steps, p.sigma, p.d_max, p.depth_offsets, targets)
        n = len(p.trackers)
        trackers = [
            SlapTracker(
                i,
                tr.state,
                pursuit,
                p.limits,
                [seeds.sensor_rng(i, a) for a in range(len(targets))],
            )
            for i, tr in enumerate(p.trackers)
        ]
        mpc = SlapMpc(
            p.mpc,
            p.limits,
            Ts=p.period,
            sigma=p.sigma,
            r_star=p.r_star,
            model=p.target_model,
            dz=p.depth_offsets,
        ).build()
        ekf = RangeArrayEKF(p.target_model, p.sigma, p.ekf.q_a, p.ekf.q_tilde, p.period)
        gsf = gaussian_sum(p.ekf.gaussian_sum, ekf)
        priors = [Estimate(0.0, t.prior, covariance_matrix(t.prior_cov)) for t in p.targets]
        deadline = p.deadline if p.deadline is not None else p.period / 2
        centre = FusionCentre(
            n,
            pursuit,
            np.array([tr.state for tr in p.trackers]),
            priors,
            ekf,
            mpc,
            deadline,
            p.compute_time,
            np.array(p.centre),
            p.kappa,
            gsf,
        )
        return [*trackers, centre]

    def metrics(self, scenario, run: RunTables) -> dict:
        """The metrics of the module docstring."""
        events, signals, records, reports = run.events, run.signals, run.records, run.reports
        p = scenario.params
        n = len(p.trackers)
        steps = _centre_steps(records, n)
        out = _estimation_metrics(p, scenario.horizon, steps)
        out.update(_pursuit_metrics(p, scenario.horizon, signals, records, n))
        solves = reports[n]["solves"]
        solve_ms = np.array([s[2] for s in solves])
        out["mpc_solves"] = len(solves)
        out["mpc_failures"] = int(sum(not s[1] for s in solves))
        out["mpc_solve_ms_median"] = float(np.median(solve_ms))
        out["mpc_solve_ms_p95"] = float(np.percentile(solve_ms, 95))
        kinds = events.column("msg_kind").to_numpy(zero_copy_only=False)
        drop = events.column("kind").to_numpy(zero_copy_only=False) == "drop"
        out["late_reports"] = int(reports[n]["late_reports"])
        out["lost_reports"] = int(np.sum(drop & (kinds == "report")))
        out["late_commands"] = int(sum(reports[i]["late_commands"] for i in range(n)))
        out["lost_commands"] = int(np.sum(drop & (kinds == "command")))
        return out

    def info(self, scenario) -> dict:
        """Per target: the optimal FIM of spec 05 §4.2 over the run's K = horizon / T_s ranges
        (ln det, Theorems 5.1-5.3) and the residuals (E1), (E2) of §4.3 of the initial
        placement, the trackers at t = 0 seen from the target's start (0 where it is ideal)."""
        p = scenario.params
        k = int(round(scenario.horizon / p.period))
        dz = p.depth_offsets  # (p, q)
        out = {"model": p.target_model, "steps": k, "targets": []}
        trackers = np.array([tr.state[:2] for tr in p.trackers])[:, None, :]
        for a, target in enumerate(p.targets):
            c = depth_ratio(dz[:, a], p.d_max)
            if p.target_model == "A":
                bound = bound_a(c, k, p.sigma)
                residual = geometry_residual_a(
                    trackers, np.array([target.start]), dz[:, a], p.d_max
                )
            else:
                bound = bound_b(c, k, p.sigma, p.period)
                residual = geometry_residual_b(
                    trackers, np.array([target.start]), dz[:, a], p.d_max
                )
            out["targets"].append(
                {
                    "bound_log_det": float(bound.log_det),
                    "bound_diag": np.diag(bound.matrix).tolist(),
                    "residual_e1": float(residual.e1),
                    "residual_e2": np.atleast_1d(residual.e2).tolist(),
                }
            )
        return out

    def figures(self, scenario, run: RunTables, folder: Path, companions=None) -> list[Path]:
        """Figs. 5.10-5.13."""
        topology, signals, records = run.topology, run.signals, run.records
        from etcsim.slap import figures

        return figures.draw(scenario, topology, signals, records, folder)


def _steps(scenario) -> int:
    """K: the steps t_k = k T_s <= horizon after step 0."""
    return math.floor(scenario.horizon / scenario.params.period + 1e-9)


def _work_check(scenario) -> list[tuple[str, str]]:
    """The OCP's work over the run within ``slap.mpc.max_work`` (`SlapMpcSpec.work`)."""
    p = scenario.params
    solves, n = _steps(scenario) + 1, len(p.trackers)
    work = p.mpc.work(n, solves)
    if work <= p.mpc.max_work:
        return []
    starts = 3 if p.mpc.multistart else 1
    return [
        (
            "slap.mpc.steps",
            f"expected at most slap.mpc.max_work = {p.mpc.max_work:g} units of MPC work "
            f"(solves x starts x decision variables^2), found {work:.3g} ({solves} solves x "
            f"{starts} starts x {p.mpc.variables(n)}^2 variables, N = {p.mpc.steps}); lower "
            "slap.mpc.steps, shorten the horizon or raise slap.mpc.max_work",
        )
    ]


def _window_check(scenario) -> list[tuple[str, str]]:
    """Every metric window holds what its metric reads: an MPC step acted on in the tail (the
    centre acts on step k by t_k + deadline), and two samples t_k on the output grid in the
    encircling window (the bearing's increments)."""
    p, horizon, dt = scenario.params, scenario.horizon, scenario.output.dt
    t = np.arange(_steps(scenario) + 1) * p.period
    deadline = p.deadline if p.deadline is not None else p.period / 2
    acted = t[(t == 0.0) | (t + deadline <= horizon + 1e-9)]
    if acted[-1] < p.report.tail_start - 1e-9:
        return [
            (
                "slap.report.tail_start",
                f"expected an MPC step in the tail window [{p.report.tail_start:g}, "
                f"{horizon:g}] s, found the last acted on at t = {acted[-1]:g} s (slap.period "
                f"{p.period:g} s)",
            )
        ]
    grid = np.abs(t / dt - np.round(t / dt)) * dt < 1e-6
    samples = t[(t > 0) & (grid | (np.abs(t - horizon) < 1e-9))]
    late = samples[samples >= p.report.encircle_start - 1e-9]
    if len(late) < 2:
        return [
            (
                "slap.report.encircle_start",
                f"expected 2 samples t_k = k slap.period on the output grid in "
                f"[{p.report.encircle_start:g}, {horizon:g}] s, found {len(late)} "
                f"(slap.period {p.period:g} s, output.dt {dt:g} s)",
            )
        ]
    return []


def gaussian_sum(spec: GaussianSumSpec, ekf: RangeArrayEKF) -> GaussianSumFilter | None:
    """The fusion centre's Gaussian-sum filter of `spec` around `ekf`; None for one point (the
    plain EKF)."""
    if spec.points == 1:
        return None
    return GaussianSumFilter(ekf, spec.points, spec.scale, spec.prune, spec.merge, spec.window)


def _centre_steps(records, n: int) -> dict[str, np.ndarray]:
    """The fusion centre's step records (agent n + 1), one row per step acted on, by column."""
    rows = records.filter(records.column("agent").to_numpy() == n + 1)
    return {name: rows.column(name).to_numpy() for name in rows.column_names if name != "hook"}


def _estimation_metrics(p: SlapParams, horizon: float, steps) -> dict:
    """PosErr, VelErr and the realised-FIM gap (S3, S7)."""
    t = steps["step"] * p.period
    acted = ~np.isnan(steps["pos_err"])
    tail = acted & (t >= p.report.tail_start - 1e-9)
    check = acted & (np.abs(t - p.report.t_check) < 1e-6)
    out = {
        "pos_err_mean_tail": float(np.mean(steps["pos_err"][tail])),
        "pos_err_t100": float(steps["pos_err"][check][0]) if check.any() else None,
    }
    if p.target_model == "B":
        out["vel_err_mean_tail"] = float(np.mean(steps["vel_err"][tail]))
        out["vel_err_t100"] = float(steps["vel_err"][check][0]) if check.any() else None
    else:
        out["vel_err_mean_tail"] = out["vel_err_t100"] = None
    last = np.flatnonzero(acted)[-1]
    out["logdet_gap_max"] = float(
        max(
            abs(steps[f"logdet_info_{a}"][last] - steps[f"logdet_fim_{a}"][last])
            for a in range(1, len(p.targets) + 1)
        )
    )
    return out


def _pursuit_metrics(p: SlapParams, horizon: float, signals, records, n: int) -> dict:
    """Distances, constraints, speeds, encircling and orthogonality (S1, S2, S4-S6)."""
    lim = p.limits
    # Only the trackers sample signals: the fusion centre's values are per step, in the records.
    t, v = scalar_matrix(signals, "v", n)
    _, r = scalar_matrix(signals, "r", n)
    _, distance = signal_matrix(signals, "distance", n)
    _, bearing = signal_matrix(signals, "bearing", n)
    commands = records.filter(np.isin(records.column("agent").to_numpy(), np.arange(1, n + 1)))
    a_v = commands.column("a_v").to_numpy()
    a_r = commands.column("a_r").to_numpy()
    excess = [
        v - lim.v_max,
        lim.v_min - v,
        r - lim.r_max,
        lim.r_min - r,
        a_v - lim.a_v_max,
        lim.a_v_min - a_v,
        a_r - lim.a_r_max,
        lim.a_r_min - a_r,
    ]
    sample = np.isclose(np.mod(t + 1e-9, p.period), 0.0, atol=1e-6) & (t > 0)
    tail = t >= p.report.tail_start - 1e-9
    out = {
        "max_distance": float(distance[sample].max()),
        "distance_violations": int(np.sum(distance[sample] >= p.r_star)),
        "constraint_violation_max": float(max(np.max(x) for x in excess)),
        "mean_speed": float(v[tail].mean()),
        "mean_abs_r": float(np.abs(r[tail]).mean()),
    }
    late = sample & (t >= p.report.encircle_start - 1e-9)
    gamma = np.unwrap(bearing[late, 0, 0])
    steps = np.diff(gamma)
    out["gamma_same_sign_fraction"] = float(max(np.mean(steps > 0), np.mean(steps < 0)))
    out["revolutions"] = float(abs(gamma[-1] - gamma[0]) / (2 * np.pi))
    if n == 2:
        cos = np.cos(bearing[tail, 0, :] - bearing[tail, 1, :])
        beta = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
        out["beta_dev_mean_deg"] = float(np.mean(np.abs(beta - 90.0)))
    else:
        out["beta_dev_mean_deg"] = None
    return out


SLAP = _Slap()
