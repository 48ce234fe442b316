"""The ``ranging`` model: range-based target localisation and single-beacon navigation (Ch. 4).

Section ``ranging:`` of a scenario. ``problem: target`` runs a tracker on a prescribed path that
ranges to a target on another (spec 04 §9.1, Example 1); ``problem: navigation`` a vehicle
whose water-relative displacement lambda(t) is prescribed, carried by an unknown constant
current, ranging to a known beacon (§9.2, Example 2). One agent carries both filters, the EKF
and the KF on the augmented LTV system (§7), on the same samples; the scenario's graph has one
node and no message crosses the channel.

Metrics (the names are fixed; the tail is the last ``ranging.tail`` seconds):
``pos_err_tail_mean_{ekf,kf_ltv}``, ``vel_err_tail_mean_{ekf,kf_ltv}`` (target; not for the
fixed model) or ``current_err_tail_mean_{ekf,kf_ltv}`` (navigation), ``prior_pos_err`` and
``prior_vel_err`` (the shared prior's errors at t = 0, before the first update; for navigation
the velocity is the current), ``innovation_abs_max_{ekf,kf_ltv}`` (m for the EKF, m^2 for the
KF-LTV's squared-range pseudo-measurement), ``updates`` (samples applied by both filters),
``dropped_late``, and the observability report of the true motion over [0, horizon]:
``gramian_rank``, ``gramian_cols``, ``gramian_lam_min``, ``verdict``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Literal

import numpy as np

from etcsim.config import config, param
from etcsim.engine.topology import Topology
from etcsim.estimation.covariances import Covariance, check_covariance, covariance_matrix
from etcsim.estimation.motion import state_dim
from etcsim.estimation.trajectories import TrajectorySpec
from etcsim.mechanisms import RunTables
from etcsim.network import MessageSpec
from etcsim.observability.agent import FILTERS, NavigationVehicle, TargetTracker
from etcsim.observability.filters import NavEKF, NavLTVKF, RangeEKF, RangeLTVKF
from etcsim.observability.regressors import ltv_model, model_degree

__all__ = ["RANGING", "FilterSpec", "RangingParams"]

FAR = 1.0e7
"""Largest coordinate or velocity, m or m/s: beyond it a range, its square in the KF-LTV and
their noise lose their meaning long before they overflow."""


@config
class FilterSpec:
    """One filter's tuning (spec 04 §9 tables); Q per sample of ``ranging.period`` (§7)."""

    P0: Covariance = param(doc="initial covariance: its diagonal, or the matrix")
    Q: Covariance = param(doc="process noise per sample of ranging.period: diagonal or matrix")
    R: float = param(
        doc="measurement noise variance (m^2; the KF-LTV's is in m^4)", gt=0.0, le=1.0e24
    )


@config
class RangingParams:
    """Section ``ranging:`` of a scenario (spec 04 §7, §9)."""

    problem: Literal["target", "navigation"] = param(
        "target", doc="target localisation (Example 1) or single-beacon navigation (Example 2)"
    )
    model: Literal["fixed", "const_velocity", "const_accel"] = param(
        "const_velocity", doc="target model of both filters (problem target): A, B or C of §2.1"
    )
    period: float = param(0.1, doc="sample period T_s of ranges (and of u_m), in s", gt=0.0)
    tail: float = param(100.0, doc="the metrics' tail window: the last `tail` seconds", gt=0.0)
    tracker: TrajectorySpec | None = param(None, doc="true tracker path p(t) (problem target)")
    target: TrajectorySpec | None = param(None, doc="true target path q(t) (problem target)")
    beacon: tuple[float, ...] | None = param(None, doc="beacon position s (navigation), m")
    start: tuple[float, ...] | None = param(None, doc="true vehicle position p(0) (navigation)")
    displacement: TrajectorySpec | None = param(
        None, doc="lambda(t) = int_0^t u (navigation); its derivative is the measured u"
    )
    current: tuple[float, ...] | None = param(None, doc="true current v_c (navigation), m/s")
    increments: Literal["velocity", "exact"] = param(
        "velocity",
        doc="navigation inputs: the last measured u_m held over each step, or the exact "
        "displacement increments (RT-14)",
    )
    prior: tuple[float, ...] = param(
        doc="initial estimate of both filters: (q0, v0[, a0]) of the target, or (p0, v_c) of "
        "the vehicle"
    )
    range_std: float = param(0.5, doc="range noise standard deviation, m", ge=0.0, le=1.0e6)
    position_cov: Covariance | None = param(
        None, doc="tracker-position noise covariance, m^2 (problem target; omitted: none)"
    )
    velocity_cov: Covariance | None = param(
        None, doc="noise covariance of the measured u_m, (m/s)^2 (navigation; omitted: none)"
    )
    ekf: FilterSpec = param(doc="EKF tuning")
    kf_ltv: FilterSpec = param(doc="KF-LTV tuning, in the order of the lifted state z")

    def check(self) -> list[tuple[str, str]]:
        """The keys of the chosen problem are given, the others are not, and sizes agree."""
        target = ("tracker", "target", "position_cov")
        navigation = ("beacon", "start", "displacement", "current", "velocity_cov")
        mine, other = (target, navigation) if self.problem == "target" else (navigation, target)
        for key in other:
            if getattr(self, key) is not None:
                return [(key, f"expected no {key} for problem {self.problem}")]
        for key in mine:
            if getattr(self, key) is None and not key.endswith("_cov"):
                return [(key, f"missing; problem {self.problem} needs it")]
        dims = {key: self._dim_of(key) for key in mine if getattr(self, key) is not None}
        n = next(iter(dims.values()))
        for key, dim in dims.items():
            if dim != n or dim not in (2, 3):
                return [(key, f"expected dimension {n} (2 or 3), found {dim}")]
        for key in ("prior", "beacon", "start", "current"):
            values = getattr(self, key)
            if values is not None and max(abs(v) for v in values) > FAR:
                return [(key, f"expected every value within +-{FAR:g}, found {list(values)}")]
        sizes = self.sizes(n)
        if len(self.prior) != sizes["ekf"]:
            return [("prior", f"expected {sizes['ekf']} numbers, found {len(self.prior)}")]
        cov_key = "position_cov" if self.problem == "target" else "velocity_cov"
        value = getattr(self, cov_key)
        errors = [] if value is None else check_covariance(cov_key, value, n, definite=False)
        for name in FILTERS:
            spec = getattr(self, name)
            errors += check_covariance(f"{name}.P0", spec.P0, sizes[name], definite=True)
            errors += check_covariance(f"{name}.Q", spec.Q, sizes[name], definite=False)
        return errors[:1]

    def _dim_of(self, key: str) -> int:
        value = getattr(self, key)
        if isinstance(value, tuple):
            return len(value[0]) if value and isinstance(value[0], tuple) else len(value)
        return value.dim

    @property
    def dim(self) -> int:
        """Spatial dimension n."""
        return self._dim_of("tracker" if self.problem == "target" else "beacon")

    @property
    def lifted_model(self) -> str:
        """The regressor model of spec 04 §8.6: the target model, or ``nav_current``."""
        return self.model if self.problem == "target" else "nav_current"

    def sizes(self, n: int) -> dict[str, int]:
        """State sizes of the EKF (kinematic) and the KF-LTV (lifted) in dimension `n`."""
        model = self.lifted_model
        return {"ekf": state_dim(n, model_degree(model)), "kf_ltv": len(ltv_model(model, n)[0])}


def observability(scenario):
    """Spec 04 §8.6 report of the scenario's true motion over [0, horizon]."""
    from etcsim.observability.report import observability_report

    p = scenario.params
    window = (0.0, scenario.horizon)
    if p.problem == "target":
        return observability_report(None, p.tracker, p.model, window=window)
    return observability_report(None, None, "nav_current", u=p.displacement, window=window)


class _Ranging:
    """The ``ranging`` mechanism (see `etcsim.mechanisms`)."""

    Params = RangingParams
    error_metric = "pos_err_tail_mean_ekf"
    message_metric = "updates"

    def check(self, scenario) -> list[tuple[str, str]]:
        """One agent, no topology events, the tail inside the horizon and holding a sample."""
        p = scenario.params
        horizon = scenario.horizon
        if p.tail > horizon:
            return [
                ("ranging.tail", f"expected at most the horizon {horizon:g} s, found {p.tail:g}")
            ]
        if p.period > horizon:
            return [
                (
                    "ranging.period",
                    f"expected at most the horizon {horizon:g} s (no range after t = 0), found "
                    f"{p.period:g}",
                )
            ]
        if horizon / p.period <= scenario.solver.max_ticks:  # else the loader refuses it
            last = math.floor(horizon / p.period + 1e-9) * p.period
            if last < horizon - p.tail - 1e-9:
                return [
                    (
                        "ranging.tail",
                        f"expected a range sample in the last {p.tail:g} s, found the last at "
                        f"t = {last:g} s (ranging.period {p.period:g} s)",
                    )
                ]
        if scenario.topology_events:
            return [("topology_events", "expected none: a ranging agent talks to no one")]
        probe = np.linspace(0.0, scenario.horizon, 1001)
        for key in ("tracker", "target", "displacement"):
            trajectory = getattr(p, key)
            if trajectory is None:
                continue
            with np.errstate(all="ignore"):
                values = np.hstack([trajectory.position(probe), trajectory.velocity(probe)])
            bad = ~np.isfinite(values).all(axis=1)
            if bad.any():
                t = probe[np.argmax(bad)]
                return [
                    (
                        f"ranging.{key}",
                        f"expected a finite path and velocity, found none at t={t:g}",
                    )
                ]
        lam0 = p.displacement.position(0.0) if p.displacement is not None else None
        if lam0 is not None and np.abs(lam0).max() > 1e-9:
            # lambda is int_0^t u (4.65): the filters and the truth start it at 0.
            return [("ranging.displacement", f"expected lambda(0) = 0, found {lam0.tolist()}")]
        n = Topology.from_spec(scenario.graph).n
        if n != 1:
            return [("graph", f"expected 1 agent (one tracker carries both filters), found {n}")]
        return []

    def has_positions(self, scenario) -> bool:
        """No: the agent sends no messages, so no channel needs positions."""
        return False

    def messages(self, scenario) -> dict[str, MessageSpec]:
        """None: a ranging agent sends no messages (spec 07 §2.2)."""
        return {}

    def tick_periods(self, scenario) -> dict[str, float]:
        """The sampling grid."""
        return {"ranging.period": scenario.params.period}

    def behaviours(self, scenario, topology, topologies, seeds):
        """One tracker (or vehicle) with its EKF and KF-LTV."""
        p = scenario.params
        n, ts = p.dim, p.period
        rngs = (seeds.sensor_rng(0, 0), seeds.sensor_rng(0, 1))
        q = {name: covariance_matrix(getattr(p, name).Q) for name in FILTERS}
        p0 = {name: covariance_matrix(getattr(p, name).P0) for name in FILTERS}
        r = {name: getattr(p, name).R for name in FILTERS}
        if p.problem == "target":
            noise = (
                np.zeros((n, n)) if p.position_cov is None else covariance_matrix(p.position_cov)
            )
            ekf = RangeEKF(p.model, n, q["ekf"], r["ekf"], ts)
            kf = RangeLTVKF(p.model, n, q["kf_ltv"], r["kf_ltv"], 0.0, ts)
            prior = (np.array(p.prior), p0["ekf"], p0["kf_ltv"])
            return [
                TargetTracker(0, p.tracker, p.target, ekf, kf, prior, ts, p.range_std, noise, rngs)
            ]
        noise = np.zeros((n, n)) if p.velocity_cov is None else covariance_matrix(p.velocity_cov)
        increments = "displacement" if p.increments == "exact" else "velocity"
        ekf = NavEKF(p.beacon, q["ekf"], r["ekf"], ts, increments)
        kf = NavLTVKF(p.beacon, q["kf_ltv"], r["kf_ltv"], 0.0, ts, increments)
        prior = (np.array(p.prior[:n]), np.array(p.prior[n:]), p0["ekf"], p0["kf_ltv"])
        vehicle = NavigationVehicle(
            0,
            np.array(p.beacon),
            p.displacement,
            np.array(p.start),
            np.array(p.current),
            ekf,
            kf,
            prior,
            ts,
            p.range_std,
            noise,
            p.increments == "exact",
            rngs,
        )
        return [vehicle]

    def metrics(self, scenario, run: RunTables) -> dict:
        """Tail errors, prior errors, innovations, counts and the observability verdict."""
        records, reports = run.records, run.reports
        p = scenario.params
        hooks = records.column("hook").to_numpy(zero_copy_only=False)
        t = records.column("t").to_numpy()
        samples = np.isin(hooks, ("start", "tick"))
        tail = samples & (t >= scenario.horizon - p.tail - 1e-9)
        second = "vel" if p.problem == "target" else "current"
        out = {}
        for name in FILTERS:
            for kind in ("pos", second):
                column = f"{kind}_err_{name}"
                if column in records.column_names:
                    out[f"{kind}_err_tail_mean_{name}"] = float(
                        np.mean(records.column(column).to_numpy()[tail])
                    )
        first = int(np.flatnonzero(hooks == "start")[0])
        row = {c: records.column(c)[first].as_py() for c in records.column_names}
        out["prior_pos_err"] = row["pos_err_ekf_prior"]
        out["prior_vel_err"] = row.get(f"{second}_err_ekf_prior")
        books = reports[0]
        for name in FILTERS:
            out[f"innovation_abs_max_{name}"] = books[name]["innovation_abs_max"]
        out["updates"] = min(books[name]["updates"] for name in FILTERS)
        out["dropped_late"] = sum(books[name]["dropped_late"] for name in FILTERS)
        report = observability(scenario)
        out["gramian_rank"] = report.rank
        out["gramian_cols"] = report.n_cols
        out["gramian_lam_min"] = report.lam_min
        out["verdict"] = report.verdict
        return out

    def info(self, scenario) -> dict:
        """The observability report (spec 04 §8.6) of the scenario's motion over its horizon,
        without the raw Gramian."""
        report = observability(scenario).to_dict()
        del report["W_raw"]
        return report

    def figures(self, scenario, run: RunTables, folder: Path, companions=None) -> list[Path]:
        """Figs. 4.5-4.6 (target) or 4.7-4.8 (navigation)."""
        signals = run.signals
        from etcsim.observability import figures

        return figures.draw(scenario, signals, folder)


RANGING = _Ranging()
