"""The ``dec`` and ``dec_coordination`` models: distributed estimation and control (thesis Ch. 6).

Both read the scenario section ``dec:``. ``dec`` simulates trackers that localise a target from
ranges with the distributed EKF and pursue it on S-T curves, coordinated through the channel
(spec 06 §1-§5, §7); ``dec_coordination`` the coordination layer alone under ideal tracking
(e = 0), for the Lemma 6.2 / 6.4 checks (spec 06 §8 S3, S6).

Metrics of ``dec`` (names fixed; each per-tracker metric is the worst tracker's value, the
largest, or for ``range_tail_min`` the smallest, with every tracker's own value in the summary's
agent entries; windows from ``dec.report``): ``xtilde_tail_mean`` (mean ||x-tilde|| over the last
``tail`` s), ``xtilde_max_after`` (max for t >= ``after``), ``xtilde_settle_time`` (from when
||x-tilde|| < ``settle_xtilde`` for good; null when it never settles, still at or above it at
the horizon), ``e_tail_mean`` (mean pursuit error ||e||, tail),
``range_tail_min`` / ``range_tail_max`` (||p - q|| for t >= ``after``), ``gamma_dot_dev_mean``
(mean |gamma' - bar-omega| for t >= ``rate_after``), ``pos_cov_sqrt_lmax_final`` (sqrt of the
largest eigenvalue of the position block of P_k|k at the last fused epoch). Network metrics:
``coord_err_tail`` and ``coord_err_after`` (max of max_ij |gamma_i - gamma_j| over the tail, and
for t >= ``rate_after``), ``coord_settle_time`` (from when that is < ``settle_coord`` for good;
null if never), ``tail_angle_dev_deg`` (max over the tail of the deviation of the horizontal
bearing gaps between neighbouring trackers, seen from the target, from 360/N degrees),
``pos_cov_sqrt_lmax_spread`` ((max - min) / mean of the final covariance root over trackers),
``dekf_broadcasts`` and ``coord_broadcasts`` (totals, the broadcasts at k = 0 and t = 0
included; per tracker ``broadcasts_dekf`` and ``broadcasts_coord`` in the agent entries),
``dekf_late`` and ``dekf_missing`` (pairs that arrived after their deadline, or were missing at
it), ``dekf_lost``, ``coord_lost``, ``dekf_stale`` and ``coord_stale`` (drops and stale
deliveries per kind). With the KLD trigger: ``dekf_savings`` (1 - broadcasts / (N epochs)) and
``kld_excess_max`` (max of D - g just after each trigger step, 0 for D where it sent: negative);
with event-triggered coordination: ``coord_savings`` (against t_f / T_c per tracker) and
``gamma_error_excess_max`` (max of |gamma - gamma-hat| - h on the output grid).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Literal

import numpy as np
import pyarrow.compute as pc

from etcsim.analysis.metrics import scalar_matrix, signal_matrix
from etcsim.config import config, param
from etcsim.consensus.mechanism import check_graphs
from etcsim.dec.agent import (
    Coordination,
    CoordinationTracker,
    DecCoordinationNetwork,
    DecTracker,
    TrackingLaw,
)
from etcsim.dec.control import input_matrix, right_inverse
from etcsim.dec.dekf import DekfSettings
from etcsim.dec.st_curves import StCurve
from etcsim.engine.network import network_report
from etcsim.engine.topology import Topology
from etcsim.estimation.covariances import Covariance, check_covariance, covariance_matrix
from etcsim.estimation.gaussian import Estimate
from etcsim.estimation.motion import substep_noise, transition
from etcsim.estimation.trajectories import TrajectorySpec
from etcsim.mechanisms import RunTables
from etcsim.network import MessageSpec
from etcsim.network.mac import RANDOM_ACCESS
from etcsim.triggers import ExpDecayThreshold

__all__ = ["DEC", "DEC_COORDINATION", "DecParams"]

_BOUNDS = {
    2: ((0.0, 2.0), (-0.4, 0.4)),
    3: ((0.0, 10.0), (-1.0, 1.0), (-1.0, 1.0), (-1.0, 1.0)),
}
"""Spec 06 §1.1 input bounds (EXTERNAL; omega_3 symmetric in 3-D)."""

MAX_LENGTH = 1e5
"""Largest magnitude of a length (m) or speed (m/s) of ``dec``: positions, priors, radii,
look-ahead, bias, range noise and depth offset. A hundred kilometres is far beyond range-only
tracking (spec 06 works at 30-80 m), and squares of such values stay far from overflow."""

MAX_ANGLE = 1e3
"""Largest magnitude of an angle (rad): gamma(0), phases, attitude. A larger initial gap between
path parameters drives v_c = -k_c sum (gamma - gamma_j) to speeds no vehicle follows."""

MAX_PATH_SPEED = 10.0
"""Largest |bar-omega|, rad/s: at spec 06's 30 m radius already 300 m/s, 150 times the trackers'
top speed; 1e308 overflowed gamma."""

MAX_RATE = 1e3
"""Largest gain k_c or k_gamma (1/s) and frequency ratio |c|: time constants below a millisecond
are no vehicle's, and the ODE would need sub-millisecond steps."""

MAX_INVERSE_VARIANCE = 1e12
"""Largest V (1/m^2): a range standard deviation of 1 micrometre."""


def _magnitude(key: str, values, limit: float, unit: str) -> list[tuple[str, str]]:
    """[(key, message)] when a value of `values` exceeds `limit` in magnitude, else []."""
    worst = max((abs(v) for v in values), default=0.0)
    if worst > limit:
        return [(key, f"expected magnitudes <= {limit:g} {unit}, found {worst:g}")]
    return []


@config
class TrackerInit:
    """Initial state and prior of one tracker (spec 06 §9.2)."""

    p: tuple[float, ...] | None = param(None, doc="initial position p(0), m (model dec)")
    attitude: tuple[float, ...] | None = param(
        None, doc="initial attitude: [psi] in 2-D, Euler angles [phi, theta, psi] (ZYX) in 3-D"
    )
    gamma: float = param(doc="initial path parameter gamma(0), rad; gamma'(0) = 0")
    x_hat: tuple[float, ...] | None = param(
        None, doc="prior mean x-hat_0 = (q, v) of the target (model dec)"
    )
    P0: Covariance | None = param(None, doc="prior covariance: its diagonal, or the matrix")

    def check(self) -> list[tuple[str, str]]:
        """Magnitudes: lengths and speeds up to `MAX_LENGTH`, angles up to `MAX_ANGLE`."""
        return [
            *_magnitude("p", self.p or (), MAX_LENGTH, "m"),
            *_magnitude("attitude", self.attitude or (), MAX_ANGLE, "rad"),
            *_magnitude("gamma", (self.gamma,), MAX_ANGLE, "rad"),
            *_magnitude("x_hat", self.x_hat or (), MAX_LENGTH, "m or m/s"),
        ][:1]


@config
class CurveSpec:
    """The S-T curves r(gamma) (6.14)-(6.17) and the nominal path speed."""

    omega_bar: float = param(doc="nominal path speed bar-omega (nonzero), rad/s")
    radii: tuple[float, ...] = param((30.0, 30.0), doc="(rx, ry) in 2-D, (rx, ry, rz) in 3-D, m")
    c: float = param(2.0, doc="frequency ratio of the vertical term (3-D), not 0 or 1")
    phases: tuple[float, ...] | None = param(
        None, doc="phase offsets gamma_0 per tracker, rad (omitted: 2 pi (i - 1) / N)"
    )

    def check(self) -> list[tuple[str, str]]:
        """Magnitudes: |bar-omega| up to `MAX_PATH_SPEED`, radii up to `MAX_LENGTH`, |c| up to
        `MAX_RATE`, phases up to `MAX_ANGLE`."""
        return [
            *_magnitude("omega_bar", (self.omega_bar,), MAX_PATH_SPEED, "rad/s"),
            *_magnitude("radii", self.radii, MAX_LENGTH, "m"),
            *_magnitude("c", (self.c,), MAX_RATE, ""),
            *_magnitude("phases", self.phases or (), MAX_ANGLE, "rad"),
        ][:1]


@config
class ControllerSpec:
    """The tracking law (spec 06 §3.3)."""

    type: Literal["I", "II"] = param("II", doc="Type I (gamma' = omega_d) or Type II")
    epsilon: tuple[float, ...] = param(doc="look-ahead vector epsilon, epsilon_1 != 0, m")
    K_p: Covariance = param(doc="gain K_p: its diagonal, or the matrix")
    k_gamma: float = param(500.0, doc="gain k_gamma of Type II, 1/s", gt=0.0, le=MAX_RATE)
    saturate: bool = param(True, doc="clip the inputs componentwise to `bounds`")
    bounds: tuple[tuple[float, float], ...] | None = param(
        None,
        doc="[lo, hi] per input (v1, omega_3) or (v1, omega_1..3); omitted: spec 06 §1.1",
    )
    target: Literal["estimate", "truth"] = param(
        "estimate", doc="the controller's target: the DEKF's estimate, or the truth plus `bias`"
    )
    bias: tuple[float, ...] | None = param(
        None, doc="constant position bias b of q-hat = q + b (target: truth), m"
    )

    def check(self) -> list[tuple[str, str]]:
        """Magnitudes: the look-ahead and the bias up to `MAX_LENGTH`."""
        return [
            *_magnitude("epsilon", self.epsilon, MAX_LENGTH, "m"),
            *_magnitude("bias", self.bias or (), MAX_LENGTH, "m"),
        ][:1]


@config
class _ZeroFloorExpDecay(ExpDecayThreshold):
    """`ExpDecayThreshold` g(t) = c0 + c1 exp(-c2 t), t in s, whose floor c0 may be zero.

    g = 0 sends every epoch or at every check, which recovers periodic communication (spec 06
    §6.1, Remark 6.10). One family with the others' ``exp_decay``, only the bound on c0 differs.
    """

    c0: float = param(doc="floor c0", ge=0.0)


@config
class DecCoordinationSpec:
    """Coordination of the path parameters (spec 06 §4, §6.2)."""

    mode: Literal["none", "periodic", "etc", "continuous"] = param(
        "periodic",
        doc="none (v_c = 0), periodic coord messages, event-triggered ones, or the oracle "
        "network (continuous, dec_coordination only)",
    )
    k_c: float = param(0.2, doc="consensus gain k_c, 1/s", gt=0.0, le=MAX_RATE)
    period: float = param(0.1, doc="period T_c of periodic coord messages, s", gt=0.0)
    threshold: _ZeroFloorExpDecay = param(
        default_factory=lambda: _ZeroFloorExpDecay(c0=0.1, c1=2.0, c2=0.05),
        doc="h(t) of the trigger (6.75), (6.81)",
    )
    delay_compensation: bool = param(
        True, doc="extrapolate a received gamma from its time stamp (spec 06 §6.2)"
    )


@config
class DekfSpec:
    """The distributed EKF (spec 06 §5)."""

    period: float = param(2.0, doc="epoch length T_s = range period, s", gt=0.0)
    V: float = param(
        doc="assumed inverse range variance V, 1/m^2 (spec 06 A1)",
        gt=0.0,
        le=MAX_INVERSE_VARIANCE,
    )
    Q: Covariance = param(doc="process noise per sub-step: its diagonal, or the matrix")
    substeps: int = param(
        20,
        doc="prediction sub-steps M per epoch (spec 06 §5.2); M x the epochs at most "
        "solver.max_ticks",
        ge=1,
    )
    pi_self: float | None = param(
        None,
        doc="fusion weight pi^[i,i] in (0, 1] (omitted: 1 / (1 + |N_in|)); neighbours share the "
        "rest; 1: each tracker keeps its local density alone (no fusion)",
    )
    mode: Literal["periodic", "etc"] = param(
        "periodic", doc="every epoch sent (Algorithm 6.2) or KLD-triggered (Algorithm 6.3)"
    )
    threshold: _ZeroFloorExpDecay = param(
        default_factory=lambda: _ZeroFloorExpDecay(c0=1.5, c1=7.5, c2=0.05),
        doc="g(t) of the KLD trigger on D = KL(p || p-bar) (6.67)-(6.68), t in s; the thesis's "
        "(6.80) in epochs is {c0: 3, c1: 15, c2: 0.025}",
    )


@config
class DecReportSpec:
    """The windows and thresholds of the metrics (spec 06 §10.2)."""

    tail: float = param(100.0, doc="tail window: the last `tail` seconds", gt=0.0)
    after: float = param(0.0, doc="start of the xtilde_max_after and range windows, s", ge=0.0)
    rate_after: float = param(
        100.0, doc="start of the gamma_dot_dev_mean and coord_err_after windows, s", ge=0.0
    )
    settle_xtilde: float = param(3.0, doc="threshold of xtilde_settle_time, m", gt=0.0)
    settle_coord: float = param(0.2, doc="threshold of coord_settle_time, rad", gt=0.0)


@config
class DecParams:
    """Section ``dec:`` of a scenario (spec 06)."""

    target: TrajectorySpec | None = param(None, doc="true target trajectory q(t) (model dec)")
    range_std: float = param(
        0.5, doc="range noise standard deviation, m (spec 06 A2)", ge=0.0, le=MAX_LENGTH
    )
    depth_offset: float = param(0.0, doc="known vertical offset h_z of the ranges, m")
    fusion_delay: float = param(
        0.0, doc="fusion deadline tau_f after each epoch, in [0, T_s), s (0: same instant)"
    )
    curve: CurveSpec = param(doc="S-T curves")
    controller: ControllerSpec | None = param(None, doc="tracking law (model dec)")
    coordination: DecCoordinationSpec = param(
        default_factory=DecCoordinationSpec, doc="coordination"
    )
    dekf: DekfSpec | None = param(None, doc="distributed EKF (model dec)")
    trackers: tuple[TrackerInit, ...] = param(doc="one initial state per tracker")
    report: DecReportSpec = param(default_factory=DecReportSpec, doc="metric windows")

    def check(self) -> list[tuple[str, str]]:
        """Magnitudes: the depth offset up to `MAX_LENGTH`."""
        return _magnitude("depth_offset", (self.depth_offset,), MAX_LENGTH, "m")


def _euler_rotation(phi: float, theta: float, psi: float) -> np.ndarray:
    """R = Rz(psi) Ry(theta) Rx(phi) (spec 06 §1.1, ZYX)."""
    cf, sf = np.cos(phi), np.sin(phi)
    ct, st = np.cos(theta), np.sin(theta)
    cp, sp = np.cos(psi), np.sin(psi)
    rz = np.array([[cp, -sp, 0.0], [sp, cp, 0.0], [0.0, 0.0, 1.0]])
    ry = np.array([[ct, 0.0, st], [0.0, 1.0, 0.0], [-st, 0.0, ct]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cf, -sf], [0.0, sf, cf]])
    return rz @ ry @ rx


def phases(p: DecParams) -> tuple[float, ...]:
    """gamma_0 per tracker: as given, or 2 pi (i - 1) / N (spec 06 §2.2, A7)."""
    n = len(p.trackers)
    return p.curve.phases or tuple(2 * np.pi * i / n for i in range(n))


def _check_dec(p: DecParams, n: int, horizon: float, max_ticks: float) -> list[tuple[str, str]]:
    """Model ``dec``: every key present, sizes consistent, matrices definite, the epoch within
    the horizon and the prediction sub-steps bounded by `max_ticks`."""
    for key in ("target", "controller", "dekf"):
        if getattr(p, key) is None:
            return [(f"dec.{key}", "missing; model dec needs it")]
    d = p.target.dim
    c, f = p.controller, p.dekf
    sizes = {
        "dec.curve.radii": (len(p.curve.radii), d),
        "dec.controller.epsilon": (len(c.epsilon), d),
    }
    if c.bias is not None:
        sizes["dec.controller.bias"] = (len(c.bias), d)
    for key, (found, wanted) in sizes.items():
        if found != wanted:
            return [(key, f"expected {wanted} numbers (the target is {d}-D), found {found}")]
    if c.epsilon[0] == 0.0:
        return [("dec.controller.epsilon", "expected epsilon_1 != 0 (else Delta is singular)")]
    if c.bias is not None and c.target != "truth":
        return [("dec.controller.bias", "expected no bias unless target is truth")]
    errors = check_covariance("dec.controller.K_p", c.K_p, d, definite=True)
    errors += check_covariance("dec.dekf.Q", f.Q, 2 * d, definite=True)
    if c.bounds is not None:
        m = 2 if d == 2 else 4
        if len(c.bounds) != m or any(len(b) != 2 or b[0] > b[1] for b in c.bounds):
            errors.append(("dec.controller.bounds", f"expected {m} pairs [lo, hi], lo <= hi"))
    if not 0.0 <= p.fusion_delay < f.period:
        errors.append(
            ("dec.fusion_delay", f"expected a value in [0, {f.period:g}) s, found {p.fusion_delay}")
        )
    if f.pi_self is not None and not 0.0 < f.pi_self <= 1.0:
        errors.append(("dec.dekf.pi_self", f"expected a value in (0, 1], found {f.pi_self}"))
    if f.period > horizon:
        errors.append(("dec.dekf.period", f"expected at most the horizon {horizon:g}"))
    # The prediction sub-steps are a periodic grid of the filter: the same guard as ticks.
    substeps = f.substeps * (max(horizon, f.period) // f.period + 1)
    if substeps > max_ticks:
        errors.append(
            (
                "dec.dekf.substeps",
                f"expected at most solver.max_ticks = {max_ticks:g} prediction sub-steps over "
                f"the horizon (substeps x epochs), found {substeps:.3g}",
            )
        )
    for i, tr in enumerate(p.trackers):
        key = f"dec.trackers.{i}"
        for name, wanted in (("p", d), ("attitude", 1 if d == 2 else 3), ("x_hat", 2 * d)):
            value = getattr(tr, name)
            if value is None or len(value) != wanted:
                found = "none" if value is None else len(value)
                errors.append((f"{key}.{name}", f"expected {wanted} numbers, found {found}"))
        if tr.P0 is None:
            errors.append((f"{key}.P0", "missing; model dec needs the prior covariance"))
        else:
            errors += check_covariance(f"{key}.P0", tr.P0, 2 * d, definite=True)
    if p.coordination.mode == "continuous":
        errors.append(
            (
                "dec.coordination.mode",
                "expected none, periodic or etc (continuous is the oracle "
                "network of dec_coordination)",
            )
        )
    if n > 1 and p.coordination.mode == "none":
        errors.append(("dec.coordination.mode", "expected periodic or etc for several trackers"))
    return errors[:1]


class _Dec:
    """The ``dec`` mechanism, and with ``full=False`` the ``dec_coordination`` one."""

    Params = DecParams
    section = "dec"

    def __init__(self, full: bool) -> None:
        self.full = full
        self.error_metric = "xtilde_tail_mean" if full else "coord_err_tail"
        self.message_metric = "dekf_broadcasts" if full else "coord_broadcasts"

    def check(self, scenario) -> list[tuple[str, str]]:
        """Sizes, the graph (strongly connected, spec 06 §1.4, with the other models' check
        and message), the windows."""
        p = scenario.params
        if scenario.topology_events:
            return [("topology_events", "expected none: Chapter 6 assumes a fixed graph")]
        n = len(p.trackers)
        errors = check_graphs(scenario, n, "dec.trackers")
        if errors:
            return errors
        if p.curve.phases is not None and len(p.curve.phases) != n:
            return [("dec.curve.phases", f"expected {n} values, found {len(p.curve.phases)}")]
        if p.curve.omega_bar == 0.0:
            return [("dec.curve.omega_bar", "expected a nonzero path speed")]
        for key in ("tail", "after", "rate_after"):
            if getattr(p.report, key) > scenario.horizon:
                return [(f"dec.report.{key}", f"expected at most the horizon {scenario.horizon:g}")]
        try:
            StCurve(tuple(p.curve.radii), 0.0, p.curve.c)
        except ValueError as exc:
            return [("dec.curve", str(exc))]
        if not self.full:
            if p.coordination.mode == "none":
                return [("dec.coordination.mode", "expected continuous, periodic or etc")]
            return []
        return _check_dec(p, n, scenario.horizon, scenario.solver.max_ticks)

    def has_positions(self, scenario) -> bool:
        """Trackers have positions; ideal tracking has none."""
        return self.full

    def tick_periods(self, scenario) -> dict[str, float]:
        """Epochs and periodic coordination messages."""
        p = scenario.params
        # `check` refuses a dec scenario without dekf; the tick guard runs before it.
        periods = {"dec.dekf.period": p.dekf.period} if self.full and p.dekf else {}
        if p.coordination.mode == "periodic":
            periods["dec.coordination.period"] = p.coordination.period
        return periods

    def messages(self, scenario) -> dict[str, MessageSpec]:
        """``dekf``: the information pair, n + n(n + 1)/2 numbers for a target state of n =
        2 x dimension (z-tilde and the upper triangle of Omega-tilde; the epoch is the stamp's);
        at most one per epoch, one every epoch when periodic. ``coord``: gamma and gamma' when
        periodic, gamma alone when event-triggered (receivers extrapolate with bar-omega, spec
        06 §6.2). Spec 07 §2.2."""
        p = scenario.params
        kinds = {}
        if self.full and p.dekf is not None:  # `check` refuses a dec scenario without dekf
            n = 2 * len(p.trackers[0].p)
            period = p.dekf.period
            every = period if p.dekf.mode == "periodic" else None
            kinds["dekf"] = MessageSpec(n + n * (n + 1) // 2, period=every, min_interval=period)
        c = p.coordination
        if c.mode == "periodic":
            kinds["coord"] = MessageSpec(2, period=c.period, refresh=True)
        elif c.mode == "etc":
            kinds["coord"] = MessageSpec(1, refresh=True)
        return kinds

    def info(self, scenario) -> dict:
        """With a MAC, the ``network`` block of spec 07 §11.2 and its consistency checks of
        the fusion deadline (the thesis assumes ideal links): ``dekf.delay_bound`` and
        ``coord.delay_bound`` (the largest age bound of their senders), ``dekf.min_delay`` =
        T_air(dekf) + tau_min, ``dekf.on_time`` (``all`` when the bound is within
        ``dec.fusion_delay``, ``none`` when even the least delay is not: every pair misses
        its epoch's fusion, ``some`` otherwise) and ``dekf.epoch_capacity`` (one pair per
        tracker per epoch fits: G_i <= T_s and load <= 1, the senders' loads summed on random
        access). Empty without a MAC."""
        channel = scenario.channel
        if not channel.network:
            return {}
        topology = Topology.from_spec(scenario.graph)
        senders = [i for i in range(topology.n) if len(topology.out_neighbours(i))]
        declared = self.messages(scenario)
        block = network_report(channel, declared, senders)
        for kind in declared:
            rows = [row for row in block["agents"].values() if kind in row["kinds"]]
            bounds = [row.get("delay_bound", block["delay_bound"]) for row in rows]
            bound = None if None in bounds else max(bounds, default=block["delay_bound"])
            block[kind] = {"delay_bound": bound}
        if "dekf" in declared:
            p = scenario.params
            dekf = block["dekf"]
            dekf["min_delay"] = block["kinds"]["dekf"]["airtime"] + block["tau_min"]
            bound, deadline = dekf["delay_bound"], p.fusion_delay
            if bound is not None and bound <= deadline:
                dekf["on_time"] = "all"
            elif dekf["min_delay"] > deadline:
                dekf["on_time"] = "none"
            else:
                dekf["on_time"] = "some"
            rows = [row for row in block["agents"].values() if "dekf" in row["kinds"]]
            if isinstance(channel.mac, RANDOM_ACCESS):  # one medium shared by every sender
                fits = sum(row.get("demand", 0.0) for row in block["agents"].values()) <= 1.0
            else:
                fits = all(row.get("load", 0.0) <= 1.0 for row in rows)
            gaps = all((row.get("gap_max") or 0.0) <= p.dekf.period for row in rows)
            dekf["epoch_capacity"] = fits and gaps
        return {"network": block}

    def _coordination(self, scenario) -> Coordination:
        c = scenario.params.coordination
        return Coordination(
            c.mode, c.k_c, c.period, c.threshold, c.delay_compensation, scenario.monitoring
        )

    def behaviours(self, scenario, topology, topologies, seeds):
        """One `DecTracker` per tracker; or the ideal-tracking agents (or oracle network)."""
        p = scenario.params
        coordination = self._coordination(scenario)
        gamma0 = [tr.gamma for tr in p.trackers]
        omega_bar = p.curve.omega_bar
        if not self.full:
            if coordination.mode == "continuous":
                return [
                    DecCoordinationNetwork(
                        gamma0, topology.laplacian(), omega_bar, coordination.k_c
                    )
                ]
            return [
                CoordinationTracker(
                    i, omega_bar, gamma0[i], topology.in_neighbours(i), coordination
                )
                for i in range(topology.n)
            ]
        d = p.target.dim
        c, f = p.controller, p.dekf
        delta = input_matrix(c.epsilon)
        bounds = np.array(c.bounds or _BOUNDS[d], dtype=float) if c.saturate else None
        step = f.period / f.substeps
        out = []
        for i, tr in enumerate(p.trackers):
            neighbours = topology.in_neighbours(i)
            law = TrackingLaw(
                curve=StCurve(tuple(p.curve.radii), phases(p)[i], p.curve.c),
                omega_bar=omega_bar,
                epsilon=np.array(c.epsilon, dtype=float),
                delta_bar=right_inverse(delta),
                k_p=covariance_matrix(c.K_p),
                k_gamma=c.k_gamma,
                law=c.type,
                bounds=bounds,
            )
            pi_self = f.pi_self if f.pi_self is not None else 1.0 / (1 + neighbours.size)
            dekf = DekfSettings(
                period=f.period,
                transition=transition(f.period, d, 1),
                noise=substep_noise(covariance_matrix(f.Q), f.period, step, d, 1),
                v=f.V,
                pi_self=pi_self if neighbours.size else 1.0,
                fusion_delay=p.fusion_delay,
                range_std=p.range_std,
                depth_offset=p.depth_offset,
                mode=f.mode,
                threshold=f.threshold,
            )
            attitude = tr.attitude[0] if d == 2 else _euler_rotation(*tr.attitude)
            oracle = None
            if c.target == "truth":
                oracle = np.array(c.bias or np.zeros(d), dtype=float)
            out.append(
                DecTracker(
                    i,
                    law,
                    coordination,
                    dekf,
                    neighbours,
                    topology.out_neighbours(i).size > 0,
                    (np.array(tr.p, dtype=float), attitude),
                    tr.gamma,
                    Estimate(0.0, tr.x_hat, covariance_matrix(tr.P0)),
                    p.target,
                    oracle,
                    seeds.sensor_rng(i, 0),
                )
            )
        return out

    def metrics(self, scenario, run: RunTables) -> dict:
        """The metrics of the module docstring."""
        events, signals, records, reports = run.events, run.signals, run.records, run.reports
        p, n = scenario.params, run.topology.n
        t, gamma = scalar_matrix(signals, "gamma", n)
        out = _coordination_metrics(p, scenario.horizon, t, gamma) if n > 1 else {}
        _, rate = scalar_matrix(signals, "gamma_dot", n)
        late = t >= p.report.rate_after - 1e-9
        per = {"gamma_dot_dev_mean": np.mean(np.abs(rate[late] - p.curve.omega_bar), axis=0)}
        sent = _equals(events, "kind", "broadcast")
        coord = _equals(events, "msg_kind", "coord")
        out["coord_broadcasts"] = int(np.sum(sent & coord))
        for kind in ("dekf", "coord") if self.full else ("coord",):
            mine = coord if kind == "coord" else _equals(events, "msg_kind", kind)
            out[f"{kind}_lost"] = int(np.sum(_equals(events, "kind", "drop") & mine))
            out[f"{kind}_stale"] = int(np.sum(_equals(events, "kind", "stale") & mine))
        if p.coordination.mode == "etc":
            baseline = n * scenario.horizon / p.coordination.period
            out["coord_savings"] = 1.0 - out["coord_broadcasts"] / baseline
            err, h = signals.column("gamma_err").to_numpy(), signals.column("h").to_numpy()
            out["gamma_error_excess_max"] = float(np.max(err - h))
        if self.full:
            per.update(_tracking_metrics(p, scenario.horizon, t, signals, records, n))
            final = per["pos_cov_sqrt_lmax_final"]
            out["pos_cov_sqrt_lmax_spread"] = float((final.max() - final.min()) / final.mean())
            if n > 1:
                out["tail_angle_dev_deg"] = _formation_deviation(p, scenario.horizon, t, signals, n)
            out["dekf_broadcasts"] = int(np.sum(sent & _equals(events, "msg_kind", "dekf")))
            for name in ("dekf_late", "dekf_missing"):
                out[name] = int(sum(rep[name] for rep in reports.values()))
            if p.dekf.mode == "etc":
                epochs = math.floor(scenario.horizon / p.dekf.period + 1e-9) + 1
                out["dekf_savings"] = 1.0 - out["dekf_broadcasts"] / (n * epochs)
                out["kld_excess_max"] = _kld_excess(records)
        # The worst tracker: the largest value, the smallest for a lower end; a NaN (a settle
        # time that never happened) is the worst and is written null.
        out.update({name: _finite_or_none(_worst(name, values)) for name, values in per.items()})
        out["agents"] = {
            str(i + 1): {name: _finite_or_none(values[i]) for name, values in per.items()}
            for i in range(n)
        }
        return out

    def figures(self, scenario, run: RunTables, folder: Path, companions=None) -> list[Path]:
        """Figs. 6.8-6.16: trajectories with ellipses, errors, gamma and gamma'."""
        from etcsim.dec import figures

        tables = (run.topology, run.events, run.signals, run.records)
        return figures.draw(scenario, *tables, folder, self.full)


def _equals(table, column: str, value: str) -> np.ndarray:
    """Rows of `table` whose string `column` is `value`, as a boolean mask.

    Compared in Arrow: ``to_numpy`` of a string column makes a Python string per row, 30 MB for
    the event log of a long run.
    """
    return pc.equal(table.column(column), value).fill_null(False).to_numpy(zero_copy_only=False)


def _worst(name: str, values: np.ndarray) -> float:
    """The worst tracker's value of metric `name`: the minimum of a lower end, else the max
    (NaN if any tracker's is NaN)."""
    return values.min() if name.endswith("_min") else values.max()


def _last_exceedance(t: np.ndarray, values: np.ndarray, threshold: float) -> float:
    """The first grid time from which `values` < `threshold` for good: 0 if always, NaN if
    never (still at or above it at the last grid time; the summary writes null)."""
    above = np.flatnonzero(values >= threshold)
    if not above.size:
        return 0.0
    k = above[-1] + 1
    return float(t[k]) if k < t.size else math.nan


def _finite_or_none(value: float) -> float | None:
    """`value` as a float, None for NaN (JSON has no NaN: a settle time that never happened)."""
    return None if math.isnan(value) else float(value)


def _coordination_metrics(p: DecParams, horizon: float, t, gamma) -> dict:
    """The pairwise coordination error max_ij |gamma_i - gamma_j| in the tail, and when it
    settles below ``settle_coord``."""
    spread = gamma.max(axis=1) - gamma.min(axis=1)
    tail = t >= horizon - p.report.tail - 1e-9
    return {
        "coord_err_tail": float(spread[tail].max()),
        "coord_err_after": float(spread[t >= p.report.rate_after - 1e-9].max()),
        "coord_settle_time": _finite_or_none(_last_exceedance(t, spread, p.report.settle_coord)),
    }


def _kld_excess(records) -> float:
    """max over the epochs of delta - g just after the trigger step, delta = 0 where it sent
    (the replica was reset): negative unless the trigger missed an epoch (spec 06 §6.1)."""
    hooks = records.column("hook").to_numpy(zero_copy_only=False)
    rows = np.isin(hooks, ("start", "tick")) & ~np.isnan(records.column("g").to_numpy())
    delta = records.column("delta").to_numpy()[rows]
    sent = records.column("sent").to_numpy()[rows] == 1.0
    after = np.where(sent, 0.0, delta)
    return float(np.max(after - records.column("g").to_numpy()[rows]))


def _formation_deviation(p: DecParams, horizon: float, t, signals, n) -> float:
    """Max over the tail of |gap - 360/N| degrees, the gaps between neighbouring horizontal
    bearings of the trackers seen from the target (Fig. 6.1: 120 degrees for N = 3)."""
    tail = t >= horizon - p.report.tail - 1e-9
    _, pos = signal_matrix(signals, "p", n)
    _, q = signal_matrix(signals, "q", n)
    rel = pos[tail][..., :2] - q[tail][..., :2]
    bearing = np.sort(np.mod(np.arctan2(rel[..., 1], rel[..., 0]), 2 * np.pi), axis=1)
    gaps = np.diff(np.concatenate([bearing, bearing[:, :1] + 2 * np.pi], axis=1), axis=1)
    return float(np.degrees(np.abs(gaps - 2 * np.pi / n)).max())


def _tracking_metrics(p: DecParams, horizon: float, t, signals, records, n) -> dict:
    """Per-tracker estimation, pursuit, range and covariance metrics, each shape (N,)."""
    r = p.report
    tail = t >= horizon - r.tail - 1e-9
    after = t >= r.after - 1e-9
    _, xt = scalar_matrix(signals, "xtilde", n)
    _, e = scalar_matrix(signals, "e", n)
    _, rng = scalar_matrix(signals, "range", n)
    hooks = records.column("hook").to_numpy(zero_copy_only=False)
    agents = records.column("agent").to_numpy()
    sd = records.column("pos_sd_max").to_numpy()
    fused = hooks == "late_tick"
    return {
        "xtilde_tail_mean": xt[tail].mean(axis=0),
        "xtilde_max_after": xt[after].max(axis=0),
        "xtilde_settle_time": np.array(
            [_last_exceedance(t, xt[:, i], r.settle_xtilde) for i in range(n)]
        ),
        "e_tail_mean": e[tail].mean(axis=0),
        "range_tail_min": rng[after].min(axis=0),
        "range_tail_max": rng[after].max(axis=0),
        "pos_cov_sqrt_lmax_final": np.array([sd[fused & (agents == i + 1)][-1] for i in range(n)]),
    }


DEC = _Dec(full=True)
DEC_COORDINATION = _Dec(full=False)
