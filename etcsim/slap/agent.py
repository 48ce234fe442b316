"""The ``slap`` behaviours (spec 05 §5.8): trackers and a fusion centre on a star graph.

`SlapTracker` integrates the acceleration-input unicycle (5.1)-(5.3), z = [x, y, chi, v, r],
under the held acceleration m = [a_v, a_r]. At every t_k = k T_s, k >= 1 (no range at t_0,
spec 05 A20), it measures its range to every target from the truth (noise from its own stream
per target, drawn even when the range exceeds d_max and is dropped) and sends a ``report``
[k, z(t_k), y_1..y_q] (NaN for a dropped range) to the fusion centre. It applies element 0 of a
``command`` plan when it arrives; at each t_k without a fresh plan it moves on to the next
element of the last plan it received, and to m = 0 once that plan is used up. A command that
arrives after its step has ended is late: its element for the current step applies.

`FusionCentre` plans step 0 from the priors in its start hook. For k >= 1 it acts as soon as
every tracker's report for step k is in, or at the deadline t_k + ``slap.deadline``: one EKF per
target on the ranges that arrived (spec 05 §5.2; with ``slap.ekf.gaussian_sum`` the first
density to meet a range is split into a Gaussian sum of EKFs, whose leading component is the
estimate until one is left, `etcsim.estimation.gaussian_sum`), the open-loop predicted ellipse
size lambda (§5.3), then the OCP (Definition 5.1) from the trackers' reported states (a missing
report: the last reported state propagated under the plan it was sent), and one addressed
``command`` per tracker with its whole plan, sent ``slap.compute_time`` after it acted. When
every start of the OCP fails the plans shifted by one step are sent instead, and the failure
counted. A report for a step already acted on is late and unused.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from etcsim.engine.behaviour import LtiDynamics, Outgoing, PassiveDefaults, Reset, TickGrid
from etcsim.estimation.fim import fim_step_linear, omega
from etcsim.estimation.gaussian import Estimate
from etcsim.estimation.gaussian_sum import GaussianSumFilter, Mixture
from etcsim.estimation.range_array import RangeArrayEKF
from etcsim.estimation.ranges import slant_range
from etcsim.slap.tracker import propagate, rhs

__all__ = ["FusionCentre", "Pursuit", "SlapTracker"]

_EMPTY = LtiDynamics(np.zeros((0, 0)), np.zeros(0))


@dataclass(frozen=True)
class Pursuit:
    """What trackers and fusion centre share (spec 05 §6.1).

    Attributes
    ----------
    period : float
        T_s of ranges and plans, s.
    steps : int
        N, the plan length.
    sigma : float
        Range noise standard deviation, m.
    d_max : float
        Largest measurable range, m (Assumption 3).
    depth_offsets : ndarray, shape (p, q)
        dz = tracker depth - target depth.
    targets : tuple
        The true targets (`etcsim.slap.targets.DriftingTarget`).
    """

    period: float
    steps: int
    sigma: float
    d_max: float
    depth_offsets: np.ndarray
    targets: tuple


def _step_of(t: float, period: float) -> int:
    return int(math.floor(t / period + 1e-9))


class SlapTracker(PassiveDefaults):
    """One tracker (spec 05 §2.1, §5.8); see the module docstring.

    Parameters
    ----------
    agent : int
        0-based id.
    z0 : array_like, shape (5,)
        [x, y, chi, v, r] at t = 0.
    pursuit : Pursuit
    limits : TrackerLimits
        The boxes on v and r its autopilot keeps.
    rngs : sequence of numpy.random.Generator
        One range-noise stream per target.
    """

    triggers = ()

    def __init__(self, agent: int, z0, pursuit: Pursuit, limits, rngs) -> None:
        self.agent, self.pursuit, self.limits, self.rngs = agent, pursuit, limits, list(rngs)
        self.z0 = np.array(z0, dtype=float)
        self.ticks = TickGrid(pursuit.period)
        self.m = np.zeros(2)
        self._plan, self._plan_step = None, -1
        self.counts = {"late_commands": 0}

    def derivative(self, t, z):
        """(5.1)-(5.3) under the held acceleration."""
        return rhs(z, self.m)

    def next_tick(self, after: float) -> float:
        """The sampling instants t_k, k >= 1."""
        return self.ticks.next(after)

    def on_tick(self, t: float, z: np.ndarray) -> Reset:
        """Ranges to every target, the report, and the next element of the last plan."""
        p = self.pursuit
        k = _step_of(t, p.period)
        ranges = []
        for alpha, target in enumerate(p.targets):
            d = float(slant_range(z[:2], target.position(t), p.depth_offsets[self.agent, alpha]))
            y = d + p.sigma * float(self.rngs[alpha].standard_normal())  # drawn even if dropped
            ranges.append(y if d <= p.d_max else math.nan)
        self._apply(k, t, z)
        payload = np.concatenate([[float(k)], z, ranges])
        record = {"step": float(k), "a_v": self.m[0], "a_r": self.m[1]}
        return Reset(z, (Outgoing("report", payload, 64 * payload.size),), record)

    def on_message(self, t: float, z: np.ndarray, msg) -> Reset:
        """A plan for step k: from now on its element for the current step."""
        k = int(round(msg.payload[0]))
        if k <= self._plan_step:
            return Reset(z)
        current = _step_of(t, self.pursuit.period)
        self.counts["late_commands"] += int(current > k)
        self._plan, self._plan_step = msg.payload[1:].reshape(-1, 2), k
        self._apply(current, t, z)
        return Reset(z, (), {"step": float(current), "a_v": self.m[0], "a_r": self.m[1]})

    def _apply(self, step: int, t: float, z: np.ndarray) -> None:
        """m = the element of the last plan for `step` (0 past its end or before any plan),
        limited so that v and r stay in their boxes until the step ends: v and r are linear in
        time under a held m, so their values at the step's end bound them. A plan applied on
        time already keeps them there (the OCP's state constraints); a late one, planned from an
        older state, might not (spec 05 S1)."""
        j = step - self._plan_step
        ok = self._plan is not None and 0 <= j < len(self._plan)
        m = self._plan[j].copy() if ok else np.zeros(2)
        left = (step + 1) * self.pursuit.period - t
        lim = self.limits
        for axis, (lo, hi) in enumerate(((lim.v_min, lim.v_max), (lim.r_min, lim.r_max))):
            value = z[3 + axis]
            m[axis] = min(max(m[axis], (lo - value) / left), (hi - value) / left)
        self.m = m

    def sample(self, t, z):
        """State, held acceleration, and range and bearing to every target."""
        p = self.pursuit
        k = np.size(t)
        columns = {
            "x": z[0],
            "y": z[1],
            "chi": z[2],
            "v": z[3],
            "r": z[4],
            "a_v": np.full(k, self.m[0]),
            "a_r": np.full(k, self.m[1]),
        }
        rel = np.stack([z[:2].T - target.position(t) for target in p.targets], axis=1)
        dz = p.depth_offsets[self.agent]
        columns["distance"] = np.sqrt(np.sum(rel**2, axis=2) + dz**2)
        columns["bearing"] = np.arctan2(rel[..., 1], rel[..., 0])
        return {self.agent: columns}

    def position(self, z):
        """(x, y), for distance-dependent channels."""
        return z[:2]

    def report(self) -> dict:
        """Commands that arrived after their step had ended."""
        return dict(self.counts)


class FusionCentre:
    """The fusion centre (spec 05 §5.1, §5.8); see the module docstring.

    Parameters
    ----------
    agent : int
        Its 0-based id (after the trackers').
    pursuit : Pursuit
    trackers0 : ndarray, shape (p, 5)
        The trackers' initial states, known to the centre.
    priors : list of Estimate
        N(c_0, P_0) per target.
    ekf : RangeArrayEKF
    mpc : object
        A built OCP (`etcsim.slap.mpc`), whose ``solve`` returns the plans.
    deadline : float
        The reports' deadline after t_k, in (0, T_s), s.
    compute_time : float
        Delay from acting to sending the commands, s.
    place : ndarray, shape (2,)
        Its position, for distance-dependent channels.
    kappa : float
        Scale of the ellipse size lambda = 2 sqrt(kappa lambda_max(P_pos)) (spec 05 A5).
    gaussian_sum : GaussianSumFilter or None
        Splits each target's density at its first range into a Gaussian sum of `ekf`s; None: the
        plain EKF throughout.
    """

    triggers = ()
    z0 = np.zeros(0)

    def __init__(
        self,
        agent: int,
        pursuit: Pursuit,
        trackers0: np.ndarray,
        priors: list[Estimate],
        ekf: RangeArrayEKF,
        mpc,
        deadline: float,
        compute_time: float,
        place: np.ndarray,
        kappa: float,
        gaussian_sum: GaussianSumFilter | None = None,
    ) -> None:
        self.agent, self.pursuit, self.ekf, self.mpc = agent, pursuit, ekf, mpc
        self.gaussian_sum = gaussian_sum
        self.n_trackers = len(trackers0)
        self.states = np.array(trackers0, dtype=float)
        self.state_step = np.zeros(self.n_trackers, dtype=int)
        self.estimates = list(priors)
        # Per target: its mixture while one is running, and whether it was split yet.
        self.mixtures: list[Mixture | None] = [None] * len(priors)
        self._split = [gaussian_sum is None] * len(priors)
        self.truth_info = [np.linalg.inv(est.cov) for est in priors]
        self.plans = [np.zeros((pursuit.steps, 2)) for _ in range(self.n_trackers)]
        self.deadlines = TickGrid(pursuit.period, offset=deadline)
        self.compute_time, self.place, self.kappa = compute_time, np.asarray(place), kappa
        self._reports: dict[int, dict[int, np.ndarray]] = {}
        self._acted = 0
        self._outbox: list[tuple[float, tuple[Outgoing, ...]]] = []
        self.solves: list[tuple[int, bool, float, int]] = []
        self.counts = {"late_reports": 0}

    def lti(self) -> LtiDynamics:
        """Nothing evolves continuously."""
        return _EMPTY

    def derivative(self, t, z):
        """Nothing evolves continuously."""
        return z

    def next_tick(self, after: float) -> float:
        """The next deadline, or the next commands to send after their compute time."""
        pending = min((at for at, _ in self._outbox if at > after), default=math.inf)
        return min(self.deadlines.next(after), pending)

    def on_start(self, t0: float, z: np.ndarray) -> Reset:
        """Step 0 from the priors (spec 05 A20: no range at t_0); the priors' errors."""
        record = self._plan(0, t0)
        record.update(self._errors(t0))
        return Reset(z, self._due(t0), record)

    def on_tick(self, t: float, z: np.ndarray) -> Reset:
        """A deadline (act on what arrived, unless done) and the commands now due."""
        record = None
        if self.deadlines.contains(t):
            k = _step_of(t - self.deadlines.offset, self.pursuit.period)
            if k > self._acted:
                record = self._act(k, t)
        return Reset(z, self._due(t), record)

    def on_message(self, t: float, z: np.ndarray, msg) -> Reset:
        """A report kept for its step; the step acted on once every report is in."""
        k = int(round(msg.payload[0]))
        if k <= self._acted:
            self.counts["late_reports"] += 1
            return Reset(z)
        self._reports.setdefault(k, {})[msg.src] = msg.payload[1:]
        record = None
        if len(self._reports[k]) == self.n_trackers:
            record = self._act(k, t)
        return Reset(z, self._due(t), record)

    # --- one step --------------------------------------------------------------------------

    def _act(self, k: int, t: float) -> dict:
        """EKF on the reports of step k, then the plan."""
        p = self.pursuit
        t_k = k * p.period
        reports = self._reports.pop(k, {})
        for old in [s for s in self._reports if s < k]:
            self.counts["late_reports"] += len(self._reports.pop(old))
        for i in range(self.n_trackers):
            if i in reports:
                self.states[i], self.state_step[i] = reports[i][:5], k
            else:
                self.states[i] = self._believed(i, k)
                self.state_step[i] = k
        for alpha, target in enumerate(p.targets):
            rows = [
                (reports[i][5 + alpha], self.states[i][:2], p.depth_offsets[i, alpha])
                for i in sorted(reports)
                if np.isfinite(reports[i][5 + alpha])
            ]
            self._estimate(alpha, target, t_k, rows)
        self._acted = k
        record = self._plan(k, t)
        record.update(self._errors(t_k))
        record["reports"] = float(len(reports))
        return record

    def _believed(self, i: int, k: int) -> np.ndarray:
        """Tracker i's state at step k without its report: the last one, under the plan sent."""
        z, p = self.states[i].copy(), self.pursuit
        for step in range(self.state_step[i], k):
            j = step - self.state_step[i]
            m = self.plans[i][j] if j < len(self.plans[i]) else np.zeros(2)
            z = propagate(z, m, p.period)
        return z

    def _estimate(self, alpha: int, target, t_k: float, rows) -> None:
        """Predict target alpha's EKF to t_k, update with `rows` (y, p_i, dz); the realised
        Bayesian FIM along the truth (spec 05 §7.2 S7), recursion (5.26) with the EKF's Q."""
        p, ekf = self.pursuit, self.ekf
        est = self.estimates[alpha]
        u = target.velocity(est.t) if ekf.model == "A" else None
        y = None
        if rows:
            y = ekf.measurement(
                t_k, [r[0] for r in rows], [r[1] for r in rows], [r[2] for r in rows]
            )
        self.estimates[alpha] = self._filter(alpha, est, t_k, u, y)
        a, q = ekf.step_matrices(p.period)
        truth_q = target.position(t_k)
        gain = sum((omega(r[1], truth_q, r[2], p.sigma) for r in rows), np.zeros((2, 2)))
        full = np.zeros((ekf.n, ekf.n))
        full[:2, :2] = gain
        self.truth_info[alpha] = fim_step_linear(self.truth_info[alpha], a, full, q)

    def _filter(self, alpha: int, est: Estimate, t_k: float, u, y) -> Estimate:
        """Target alpha's estimate at t_k from `est` and the ranges `y` (None: none arrived):
        its EKF, or the Gaussian sum split from the first density a range meets, whose leading
        component is the estimate until the mixture settles."""
        ekf, gsf, mix = self.ekf, self.gaussian_sum, self.mixtures[alpha]
        if mix is None:
            prior = ekf.predict(est, t_k, u)
            if y is None:
                return prior
            if self._split[alpha]:
                return ekf.update(prior, y).estimate
            self._split[alpha] = True
            mix = gsf.split(prior)
        else:
            mix = gsf.predict(mix, t_k, u)
        if y is not None:
            mix = gsf.reduce(gsf.update(mix, y))
        self.mixtures[alpha] = None if gsf.settled(mix) else mix
        return mix.leading

    def _lambdas(self) -> np.ndarray:
        """lambda_n = 2 sqrt(kappa lambda_max(P-bar_n pos)), n = k+1..k+N, per target (§5.3)."""
        p, ekf = self.pursuit, self.ekf
        out = np.empty((len(self.estimates), p.steps))
        a, q = ekf.step_matrices(p.period)
        for alpha, est in enumerate(self.estimates):
            cov = est.cov
            for n in range(p.steps):
                cov = a @ cov @ a.T + q
                out[alpha, n] = 2.0 * math.sqrt(self.kappa * np.linalg.eigvalsh(cov[:2, :2])[-1])
        return out

    def _plan(self, k: int, t: float) -> dict:
        """Solve the OCP at step k; send each tracker its plan after the compute time."""
        p = self.pursuit
        t_k = k * p.period
        velocities = [target.velocity(t_k) for target in p.targets]
        solution = self.mpc.solve(
            self.states,
            np.array([est.mean for est in self.estimates]),
            np.array([np.linalg.inv(est.cov) for est in self.estimates]),
            self._lambdas(),
            np.array(velocities) if self.ekf.model == "A" else None,
        )
        if solution.success:
            self.plans = [np.asarray(plan, dtype=float) for plan in solution.plans]
        else:
            self.plans = [np.vstack([plan[1:], np.zeros((1, 2))]) for plan in self.plans]
        self.solves.append((k, solution.success, solution.solve_ms, solution.n_succeeded))
        outbox = tuple(
            Outgoing(
                "command", np.concatenate([[float(k)], plan.ravel()]), 64 * (1 + plan.size), (i,)
            )
            for i, plan in enumerate(self.plans)
        )
        self._outbox.append((t + self.compute_time, outbox))
        # No wall-clock time here: the records of a seed are the same to the byte in every
        # run, and the solve times go to summary.json's mpc_solve_ms_* alone (via `report`).
        return {"step": float(k), "solved": float(solution.success)}

    def _due(self, t: float) -> tuple[Outgoing, ...]:
        """The commands whose compute time has passed."""
        due = [item for item in self._outbox if item[0] <= t + 1e-12]
        self._outbox = [item for item in self._outbox if item[0] > t + 1e-12]
        return tuple(out for _, batch in due for out in batch)

    def _errors(self, t_k: float) -> dict:
        """PosErr and VelErr (5.60), sums over targets; per target the estimate, its covariance,
        and ln det of P-hat^-1 against the realised Bayesian FIM (S7); with a Gaussian sum, its
        components and the leading weight (1 and 1 once settled)."""
        pos = vel = 0.0
        record = {}
        for alpha, (est, target) in enumerate(
            zip(self.estimates, self.pursuit.targets, strict=True)
        ):
            pos += float(np.linalg.norm(est.mean[:2] - target.position(t_k)))
            if self.ekf.model == "B":
                vel += float(np.linalg.norm(est.mean[2:] - target.velocity(t_k)))
            record[f"x_hat_{alpha + 1}"] = est.mean
            record[f"P_{alpha + 1}"] = est.cov[:2, :2].ravel()
            record[f"logdet_info_{alpha + 1}"] = -float(np.linalg.slogdet(est.cov)[1])
            record[f"logdet_fim_{alpha + 1}"] = float(np.linalg.slogdet(self.truth_info[alpha])[1])
        if self.gaussian_sum is not None:
            for alpha, mix in enumerate(self.mixtures):
                running = mix is not None
                record[f"components_{alpha + 1}"] = float(len(mix) if running else 1)
                record[f"leading_weight_{alpha + 1}"] = float(mix.weights.max() if running else 1)
        record["pos_err"] = pos
        if self.ekf.model == "B":
            record["vel_err"] = vel
        return record

    def sample(self, t, z):
        """The fusion centre reports no signals: its values are per step, in the records."""
        return {}

    def position(self, z):
        """Where it is, for distance-dependent channels."""
        return self.place

    def report(self) -> dict:
        """Every OCP solve (step, success, wall ms, starts that succeeded) and late reports."""
        return {"solves": [list(s) for s in self.solves], **self.counts}
