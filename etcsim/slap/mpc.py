"""The FIM MPC for range-based SLAP (spec 05 §5.3-5.6): the OCP of Definition 5.1 in CasADi.

Objective (5.57): J = J_FIM + rho1 J_Track + rho2 J_Input + rho3 J_Energy, with

* J_FIM = -sum_alpha ln det I^alpha_{k+N} (5.55), the predicted Bayesian FIM at the end of the
  horizon, started from the prior information (P^alpha_k)^-1 and grown with the plug-in
  Omega = rel rel' / (d^2 sigma^2) at the predicted target mean (§3.4, A4), rel = p^i - q^alpha
  and d the 3-D range (A6). Model A (position): I_{n+1} = I_n + sum_i Omega; model B (position
  and velocity): I_{n+1} = A_B^-T I_n A_B^-1 + sum_i Diag(Omega, 0) (§3.5, §3.6);
* J_Track = sum_{i, alpha, n} B_delta(r* - d_n - lambda_n - sigma) (5.56), the relaxed barrier;
* J_Input = sum_{i, n} ||m_n||^2_K and J_Energy = sum_{i, n} ||[v_n, r_n]||^2_E (n = k..k+N-1).

Transcription: multiple shooting, with decision variables Z^i (5 x (N+1)) and M^i (2 x N) per
tracker, the RK4 g_d of `etcsim.slap.tracker` as equality constraints, and simple bounds on m
and on v, r of the predicted states (5.58d). The targets are predicted with model A at the held
known velocity u_k (A7) or with x_{n+1} = A_B x_n. The NLP is built once on SX in `build` (the
FIM is built functionally, a new expression per step) and solved by IPOPT from up to three
initial guesses (§5.6, A19); the solver is never pickled (design §7).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Literal

import casadi as ca
import numpy as np

from etcsim.config import config, param
from etcsim.interrupts import call_interruptibly
from etcsim.ocp import ipopt_succeeded
from etcsim.slap.tracker import TrackerLimits, rk4

__all__ = [
    "MAX_STEPS",
    "MAX_SUBSTEPS",
    "MAX_WEIGHT",
    "SlapMpcSolution",
    "SlapMpcSpec",
    "SlapMpc",
    "check_floor",
    "logdet",
    "relaxed_barrier",
]

MAX_STEPS = 10_000
"""Largest horizon N, a plain sanity bound; ``max_work`` refuses far smaller ones per run."""
MAX_SUBSTEPS = 100
"""Largest number of RK4 substeps M per sample (spec A2 uses 4)."""
MAX_WEIGHT = 1.0e12
"""Largest weight in rho, E and K (near 1e308 the objective's gradient overflows)."""


@config
class SlapMpcSpec:
    """Section ``slap.mpc``: the OCP (5.57) and its transcription (spec 05 §5.4-5.6)."""

    steps: int = param(6, doc="horizon N, in samples of T_s", ge=1, le=MAX_STEPS)
    substeps: int = param(
        4, doc="RK4 substeps M per sample in the OCP's g_d", ge=1, le=MAX_SUBSTEPS
    )
    rho: tuple[float, float, float] = param(
        (0.01, 0.0, 0.0), doc="weights (rho1, rho2, rho3) of J_Track, J_Input and J_Energy"
    )
    E: tuple[float, float] = param(
        (0.001, 0.01), doc="diagonal of E_i, the J_Energy weight on [v, r]"
    )
    K: tuple[float, float] = param(
        (1.0, 1.0), doc="diagonal of K_i, the J_Input weight on [a_v, a_r]"
    )
    barrier_delta: float = param(
        1.0, doc="delta of the relaxed barrier B_delta of J_Track, in m", gt=0.0, le=1.0e6
    )
    min_speed: float = param(
        0.0,
        doc="floor on the predicted speed v, m/s (0: v_min alone); the floor is lowered to what "
        "a_v_max can reach from the current speed",
        ge=0.0,
    )
    multistart: bool = param(
        True, doc="also start from (a_v max, a_r min) and (a_v max, a_r max); keep the best"
    )
    max_iter: int = param(300, doc="IPOPT iteration limit per start", ge=1)
    tol: float = param(1e-6, doc="IPOPT convergence tolerance", gt=0.0)
    max_work: float = param(
        5.0e7,
        doc="limit on the OCP's work over the run: solves x starts x (decision variables)^2, "
        "with p (7 N + 5) variables per solve; raise it for longer runs",
        gt=0.0,
    )

    def check(self) -> list[tuple[str, str]]:
        """Weights rho, E and K in [0, 1e12]."""
        for key, values in (("rho", self.rho), ("E", self.E), ("K", self.K)):
            if any(not 0 <= v <= MAX_WEIGHT for v in values):
                return [(key, f"expected values in [0, {MAX_WEIGHT:g}], found {list(values)}")]
        return []

    def variables(self, n_trackers: int) -> int:
        """Decision variables of one OCP: the inputs M^i (2 x N) and states Z^i (5 x (N + 1))
        of every tracker, p (7 N + 5)."""
        return n_trackers * (7 * self.steps + 5)

    def work(self, n_trackers: int, solves: int) -> int:
        """The OCP's work over a run of `solves` steps: solves x starts x variables^2.

        IPOPT's time per step grows about as the square of the variables, not linearly: Sim 1-A
        took 18, 35, 135 and 378 ms per step (three starts) at N = 6, 12, 24 and 36, about
        2-3 us per unit of this measure. Sim 2's shipped run (p = 2, N = 6, 201 steps) is
        5.3e6 units; Sim 1-A with N = 60 is 1.1e8 (issue 22 measured 5 s per step).
        """
        starts = 3 if self.multistart else 1
        return solves * starts * self.variables(n_trackers) ** 2


def check_floor(spec: SlapMpcSpec, limits: TrackerLimits) -> list[tuple[str, str]]:
    """``spec.min_speed`` at most ``limits.v_max``: a higher floor leaves no feasible speed
    once a_v_max can reach it, and IPOPT refuses bounds that cross.

    Parameters
    ----------
    spec : SlapMpcSpec
        The OCP, with its speed floor ``min_speed``.
    limits : TrackerLimits
        The trackers' boxes, with ``v_max``.

    Returns
    -------
    list of (key, message)
        ``("min_speed", ...)`` when the floor is above v_max; empty otherwise.
    """
    if spec.min_speed > limits.v_max:
        return [
            (
                "min_speed",
                f"expected at most limits.v_max = {limits.v_max:g} m/s (a higher floor leaves "
                f"no feasible speed), found {spec.min_speed:g}",
            )
        ]
    return []


@dataclass(frozen=True)
class SlapMpcSolution:
    """The best plan of one OCP solve (all starts together).

    Parameters
    ----------
    plans : tuple of ndarray, shape (N, 2), or None
        Per tracker, the planned accelerations [a_v, a_r] for t_k .. t_{k+N-1}, clipped to the
        input box; None when every start failed (the caller then applies the next element of
        its previous plan, and m = 0 once that runs out, spec §5.6).
    success : bool
        Whether at least one start ended in Solve_Succeeded or Solved_To_Acceptable_Level.
    objective : float
        J (5.57) of the kept solve; nan on failure.
    n_succeeded : int
        Number of starts that succeeded.
    solve_ms : float
        Wall time of the whole solve (every start), in ms.
    iterations : int
        IPOPT iterations summed over the starts.
    """

    plans: tuple[np.ndarray, ...] | None
    success: bool
    objective: float
    n_succeeded: int
    solve_ms: float
    iterations: int


def _casadi(*values) -> bool:
    return any(isinstance(v, ca.SX | ca.MX | ca.DM) for v in values)


def relaxed_barrier(s, delta: float):
    """B_delta (spec §5.4): -ln s for s > delta, else ((s/delta - 2)^2 - 1) / 2 - ln delta.

    The two branches agree at s = delta in value and in the first two derivatives (C^2).

    Parameters
    ----------
    s : float, ndarray or casadi SX/MX
        Barrier argument, here r* - d - lambda - sigma, in m.
    delta : float
        Relaxation point, > 0, in m.

    Returns
    -------
    float, ndarray or casadi expression, of the shape of `s`.
    """
    symbolic = _casadi(s)
    where, log, fmax = (ca.if_else, ca.log, ca.fmax) if symbolic else (np.where, np.log, np.fmax)
    quadratic = 0.5 * (((s - 2 * delta) / delta) ** 2 - 1) - math.log(delta)
    # fmax keeps the unused branch finite, so neither branch nor its derivative is ever nan.
    value = where(s > delta, -log(fmax(s, delta)), quadratic)
    return value if symbolic or np.ndim(value) else float(value)


def logdet(info):
    """ln det of a 2 x 2 or 4 x 4 information matrix, in closed and Schur form (spec §5.6).

    For 4 x 4, ln det [[A, B], [C, D]] = ln det A + ln det(D - C A^-1 B) with 2 x 2 blocks and
    the explicit inverse of A, written with arithmetic only so that it serves numpy and CasADi.

    Parameters
    ----------
    info : ndarray or casadi SX/MX, shape (2, 2) or (4, 4)
        Information matrix, positive definite.

    Returns
    -------
    float or casadi expression.
    """
    log = ca.log if _casadi(info) else np.log
    n = info.shape[0]
    if info.shape != (n, n) or n not in (2, 4):
        raise ValueError(f"`info` must have shape (2, 2) or (4, 4), found {info.shape}")
    det_a = info[0, 0] * info[1, 1] - info[0, 1] * info[1, 0]
    if n == 2:
        return log(det_a)
    inv = ((info[1, 1] / det_a, -info[0, 1] / det_a), (-info[1, 0] / det_a, info[0, 0] / det_a))
    s = [
        [
            info[2 + j, 2 + k]
            - sum(info[2 + j, a] * inv[a][b] * info[b, 2 + k] for a in range(2) for b in range(2))
            for k in range(2)
        ]
        for j in range(2)
    ]
    return log(det_a) + log(s[0][0] * s[1][1] - s[0][1] * s[1][0])


class SlapMpc:
    """OCP of Definition 5.1 for p trackers and q targets; `build` once, then `solve` every T_s.

    Life cycle: ``SlapMpc(...)`` stores the problem data, `build` transcribes the NLP and creates
    one IPOPT solver, and each `solve` updates only the parameters (tracker states, target
    means, prior information, lambda, and for model A the known velocities). Each solve starts
    from (i) the previous plan shifted by one step with its last input repeated (m = 0 at the
    first solve) and, with ``spec.multistart``, from (ii) (a_v max, a_r min) and (iii)
    (a_v max, a_r max) held over the horizon; the states of a guess are rolled out through g_d
    with the inputs saturated so that v and r stay in their boxes. The successful start with the
    lowest objective is kept.

    Parameters
    ----------
    spec : SlapMpcSpec
        Horizon, weights and solver options.
    limits : TrackerLimits
        Boxes on v, r, a_v and a_r, shared by every tracker.
    Ts : float
        Sampling period, in s.
    sigma : float
        Standard deviation of the range noise, in m.
    r_star : float
        Pursuit radius r*, in m.
    model : {"A", "B"}
        Target model: A (position, known velocity) or B (position and velocity).
    dz : array_like, shape (p, q)
        Depth offsets z^i - z_T^alpha, in m, per tracker i and target alpha.
    """

    def __init__(
        self,
        spec: SlapMpcSpec,
        limits: TrackerLimits,
        *,
        Ts: float,
        sigma: float,
        r_star: float,
        model: Literal["A", "B"],
        dz,
    ) -> None:
        dz = np.array(dz, dtype=float)
        if dz.ndim != 2 or min(dz.shape) < 1:
            raise ValueError(f"`dz` must have shape (p, q) with p, q >= 1, found {dz.shape}")
        if model not in ("A", "B"):
            raise ValueError(f"`model` must be 'A' or 'B', found {model!r}")
        for name, value in (("Ts", Ts), ("sigma", sigma), ("r_star", r_star)):
            if not value > 0:
                raise ValueError(f"`{name}` must be positive, found {value}")
        for key, message in [*spec.check(), *limits.check(), *check_floor(spec, limits)]:
            raise ValueError(f"`{key}`: {message}")
        self.spec, self.limits = spec, limits
        self.Ts, self.sigma, self.r_star, self.model, self.dz = Ts, sigma, r_star, model, dz
        self.n_trackers, self.n_targets = dz.shape
        self.nx = 2 if model == "A" else 4
        self._solver = None
        self._previous = None  # the last plan, shape (p, N, 2), aligned with its solve's t_k

    # -- transcription -------------------------------------------------------------------------

    def _objective(self, Z, M, z_hat, info, lam, vel):
        """J (5.57) of the states Z, inputs M and the parameters, as one SX expression."""
        N, ts, sigma = self.spec.steps, self.Ts, self.sigma
        rho1, rho2, rho3 = self.spec.rho
        E, K = ca.diag(ca.DM(self.spec.E)), ca.diag(ca.DM(self.spec.K))
        phi = ca.DM(np.block([[np.eye(2), -ts * np.eye(2)], [np.zeros((2, 2)), np.eye(2)]]))
        a_b = ca.DM(np.block([[np.eye(2), ts * np.eye(2)], [np.zeros((2, 2)), np.eye(2)]]))
        j_fim = j_track = j_input = j_energy = 0
        for a in range(self.n_targets):
            x, fim = z_hat[a], info[a]
            for n in range(N):
                if self.model == "A":
                    x = x + ts * vel[a]
                else:
                    x = a_b @ x
                    fim = phi.T @ fim @ phi
                omega_sum = ca.SX.zeros(2, 2)
                for i in range(self.n_trackers):
                    rel = Z[i][0:2, n + 1] - x[0:2]
                    d2 = ca.sumsqr(rel) + self.dz[i, a] ** 2
                    omega_sum = omega_sum + (rel @ rel.T) / (d2 * sigma**2)
                    slack = self.r_star - ca.sqrt(d2) - lam[a][n] - sigma
                    j_track = j_track + relaxed_barrier(slack, self.spec.barrier_delta)
                if self.model == "A":
                    fim = fim + omega_sum
                else:
                    fim = fim + ca.diagcat(omega_sum, ca.SX.zeros(2, 2))
            j_fim = j_fim - logdet(fim)
        for i in range(self.n_trackers):
            for n in range(N):
                e, m = Z[i][3:5, n], M[i][:, n]
                j_energy = j_energy + ca.bilin(E, e, e)
                j_input = j_input + ca.bilin(K, m, m)
        return j_fim + rho1 * j_track + rho2 * j_input + rho3 * j_energy

    def build(self) -> SlapMpc:
        """Transcribe the OCP on SX and create the IPOPT solver (once per run)."""
        N, p, q, nx = self.spec.steps, self.n_trackers, self.n_targets, self.nx
        Z = [ca.SX.sym(f"Z{i}", 5, N + 1) for i in range(p)]
        M = [ca.SX.sym(f"M{i}", 2, N) for i in range(p)]
        z0 = [ca.SX.sym(f"z0_{i}", 5) for i in range(p)]
        z_hat = [ca.SX.sym(f"xhat{a}", nx) for a in range(q)]
        info = [ca.SX.sym(f"I0_{a}", nx, nx) for a in range(q)]
        lam = [ca.SX.sym(f"lambda{a}", N) for a in range(q)]
        vel = [ca.SX.sym(f"u{a}", 2) for a in range(q)] if self.model == "A" else []
        g = []
        for i in range(p):
            g.append(Z[i][:, 0] - z0[i])
            for n in range(N):
                step = rk4(Z[i][:, n], M[i][:, n], self.Ts, self.spec.substeps)
                g.append(Z[i][:, n + 1] - step)
        w = ca.vertcat(*[ca.vertcat(ca.vec(M[i]), ca.vec(Z[i])) for i in range(p)])
        per_target = [
            ca.vertcat(z_hat[a], ca.vec(info[a]), lam[a], *(vel[a : a + 1])) for a in range(q)
        ]
        params = ca.vertcat(*z0, *per_target)
        cost = self._objective(Z, M, z_hat, info, lam, vel)
        nlp = {"x": w, "f": cost, "g": ca.vertcat(*g), "p": params}
        # Adaptive mu: IPOPT's monotone default (mu_init 0.1) pushes a warm start far off the
        # previous optimum; adaptive mu halved the iterations of the shifted start in Sim 1-A
        # and kept the cold starts as fast. Shifted duals with warm_start_init_point were slower.
        opts = {
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
            "print_time": False,
            "ipopt.tol": self.spec.tol,
            "ipopt.max_iter": self.spec.max_iter,
            "ipopt.mu_strategy": "adaptive",
        }
        self._solver = ca.nlpsol("slap_mpc", "ipopt", nlp, opts)
        self._cost = ca.Function("slap_cost", [w, params], [cost])
        self._lbg = self._ubg = np.zeros(sum(c.numel() for c in g))
        lim = self.limits
        inf = np.inf
        lbm, ubm = np.tile([lim.a_v_min, lim.a_r_min], N), np.tile([lim.a_v_max, lim.a_r_max], N)
        lbz = np.concatenate(
            [np.full(5, -inf), np.tile([-inf, -inf, -inf, lim.v_min, lim.r_min], N)]
        )
        ubz = np.concatenate([np.full(5, inf), np.tile([inf, inf, inf, lim.v_max, lim.r_max], N)])
        self._lbx = np.tile(np.concatenate([lbm, lbz]), p)
        self._ubx = np.tile(np.concatenate([ubm, ubz]), p)
        return self

    # -- parameters and guesses ---------------------------------------------------------------

    def _parameters(self, trackers, means, information, lambdas, velocities):
        """The parameter vector of the NLP, and the tracker states as an array."""
        p, q, nx, N = self.n_trackers, self.n_targets, self.nx, self.spec.steps
        trackers = _shaped(trackers, (p, 5), "trackers")
        means = _shaped(means, (q, nx), "means")
        information = _shaped(information, (q, nx, nx), "information")
        lambdas = _shaped(lambdas, (q, N), "lambdas")
        if self.model == "A":
            if velocities is None:
                raise ValueError("model A needs the known target `velocities`, shape (q, 2)")
            velocities = _shaped(velocities, (q, 2), "velocities")
        elif velocities is not None:
            raise ValueError("model B estimates the target velocities: `velocities` must be None")
        parts = [trackers.ravel()]
        for a in range(q):
            sym = 0.5 * (information[a] + information[a].T)
            parts += [means[a], sym.ravel(order="F"), lambdas[a]]
            if self.model == "A":
                parts.append(velocities[a])
        return np.concatenate(parts), trackers

    def _speed_floors(self, trackers: np.ndarray) -> np.ndarray:
        """Lower bounds on the predicted speeds v_{k+1..k+N}, shape (p, N): v_min, raised to
        ``spec.min_speed`` where a_v_max can reach it from the current speed.

        Why a floor: at v = 0 the cost does not depend on a_r (a tracker at rest cannot turn),
        and a tracker stopped with its heading away from the targets is the best plan of a
        12 s horizon from every start (turning round from rest takes about 30 s): it stays
        parked while the targets drift past r*. Spec 05 §5.6 expected the three starts to cure
        this; here they do not (diagnosed on Sim 2-B: every start converges to the parked
        plan), and a floor of 0.1 m/s in the planner does.
        """
        lim, ts, N = self.limits, self.Ts, self.spec.steps
        reach = trackers[:, 3:4] + ts * lim.a_v_max * np.arange(1, N + 1)
        return np.maximum(lim.v_min, np.minimum(self.spec.min_speed, reach))

    def _bounds(self, floors: np.ndarray) -> np.ndarray:
        """The decision vector's lower bounds with the speed floors of this solve."""
        lbx = self._lbx.copy()
        N = self.spec.steps
        block = 2 * N + 5 * (N + 1)
        for i, floor in enumerate(floors):
            lbx[i * block + 2 * N + 5 * np.arange(1, N + 1) + 3] = floor
        return lbx

    def _rollout(self, trackers, plans, saturate: bool) -> np.ndarray:
        """Decision vector [vec M^i, vec Z^i]_i of `plans` (p, N, 2) from the tracker states."""
        lim, ts, N = self.limits, self.Ts, self.spec.steps
        floors = self._speed_floors(np.asarray(trackers, dtype=float))
        parts = []
        for z, plan, floor in zip(trackers, plans, floors, strict=True):
            plan = np.array(plan, dtype=float)
            states = [z]
            for n in range(N):
                if saturate:
                    # v and r change by exactly a T_s over a sample: keep them in their boxes.
                    v, r = states[-1][3], states[-1][4]
                    a_v = np.clip(plan[n, 0], (floor[n] - v) / ts, (lim.v_max - v) / ts)
                    a_r = np.clip(plan[n, 1], (lim.r_min - r) / ts, (lim.r_max - r) / ts)
                    plan[n] = np.clip(
                        [a_v, a_r], [lim.a_v_min, lim.a_r_min], [lim.a_v_max, lim.a_r_max]
                    )
                states.append(rk4(states[-1], plan[n], ts, self.spec.substeps))
            parts += [plan.ravel(), np.concatenate(states)]
        return np.concatenate(parts)

    def _shifted(self) -> np.ndarray | None:
        """The previous plan shifted by one step, its last input repeated."""
        if self._previous is None:
            return None
        return np.concatenate([self._previous[:, 1:], self._previous[:, -1:]], axis=1)

    def _guesses(self) -> list[np.ndarray]:
        p, N, lim = self.n_trackers, self.spec.steps, self.limits
        first = self._shifted()
        if first is None:
            first = np.zeros((p, N, 2))
        if not self.spec.multistart:
            return [first]
        low = np.broadcast_to([lim.a_v_max, lim.a_r_min], (p, N, 2))
        high = np.broadcast_to([lim.a_v_max, lim.a_r_max], (p, N, 2))
        return [first, low, high]

    def _plans(self, w) -> np.ndarray:
        N, lim = self.spec.steps, self.limits
        block = 2 * N + 5 * (N + 1)
        plans = np.stack(
            [w[i * block : i * block + 2 * N].reshape(N, 2) for i in range(self.n_trackers)]
        )
        # IPOPT may relax the simple bounds by about 1e-8: clip to the input box.
        return np.clip(plans, [lim.a_v_min, lim.a_r_min], [lim.a_v_max, lim.a_r_max])

    # -- the verbs -----------------------------------------------------------------------------

    def solve(
        self, trackers, means, information, lambdas, velocities=None, guesses=None
    ) -> SlapMpcSolution:
        """Solve the OCP at t_k from every initial guess and keep the best successful solve.

        Parameters
        ----------
        trackers : array_like, shape (p, 5)
            Tracker states z^i_k = [x, y, chi, v, r].
        means : array_like, shape (q, 2) for model A or (q, 4) for model B
            Target estimates x^alpha_k (position, and velocity for B).
        information : array_like, shape (q, 2, 2) or (q, 4, 4)
            Prior information (P^alpha_k)^-1 per target, positive definite.
        lambdas : array_like, shape (q, N)
            Uncertainty margins lambda^alpha_{k+1..k+N} of J_Track, in m.
        velocities : array_like, shape (q, 2), optional
            Model A only (then required): the known target velocities u^alpha_k, held over the
            horizon (A7), in m/s.
        guesses : sequence of array_like, shape (p, N, 2), optional
            Initial plans to start from, instead of the starts of §5.6.

        Returns
        -------
        SlapMpcSolution
            With ``success=False`` and ``plans=None`` when every start failed; the next solve
            then starts from the previous plan shifted once more.
        """
        if self._solver is None:
            raise RuntimeError("call build() before solve()")
        params, trackers = self._parameters(trackers, means, information, lambdas, velocities)
        shape = (self.n_trackers, self.spec.steps, 2)
        if guesses is None:
            starts = self._guesses()
        else:
            starts = [_shaped(plan, shape, "guesses") for plan in guesses]
        begin = time.perf_counter()
        lbx = self._bounds(self._speed_floors(trackers))
        best, n_ok, iterations = None, 0, 0
        for plan in starts:
            w0 = self._rollout(trackers, plan, saturate=True)
            # IPOPT would swallow a Ctrl-C as a failed solve: raise it instead (etcsim.interrupts).
            sol = call_interruptibly(
                self._solver,
                x0=w0,
                p=params,
                lbx=lbx,
                ubx=self._ubx,
                lbg=self._lbg,
                ubg=self._ubg,
            )
            stats = self._solver.stats()
            iterations += int(stats.get("iter_count", 0))
            if not ipopt_succeeded(stats):
                continue
            n_ok += 1
            objective = float(sol["f"])
            if best is None or objective < best[0]:
                best = (objective, np.asarray(sol["x"]).ravel())
        if best is None:
            # The caller applies the next element of the previous plan: keep it aligned.
            self._previous = self._shifted()
            ms = 1e3 * (time.perf_counter() - begin)
            return SlapMpcSolution(None, False, math.nan, 0, ms, iterations)
        plans = self._plans(best[1])
        self._previous = plans
        ms = 1e3 * (time.perf_counter() - begin)
        frozen = []
        for plan in plans:
            plan = plan.copy()
            plan.setflags(write=False)
            frozen.append(plan)
        return SlapMpcSolution(tuple(frozen), True, best[0], n_ok, ms, iterations)

    def cost(self, plans, trackers, means, information, lambdas, velocities=None) -> float:
        """J (5.57) of given plans, states rolled out through g_d (the OCP's own expressions).

        Parameters
        ----------
        plans : array_like, shape (p, N, 2)
            Accelerations [a_v, a_r] per tracker and step; not clipped or saturated.
        trackers, means, information, lambdas, velocities
            As for `solve`.

        Returns
        -------
        float
        """
        if self._solver is None:
            raise RuntimeError("call build() before cost()")
        params, trackers = self._parameters(trackers, means, information, lambdas, velocities)
        plans = _shaped(plans, (self.n_trackers, self.spec.steps, 2), "plans")
        w = self._rollout(trackers, plans, saturate=False)
        return float(self._cost(w, params))

    def reset(self) -> None:
        """Forget the previous plan: the next solve starts as the first one does."""
        self._previous = None


def _shaped(value, shape, name) -> np.ndarray:
    array = np.array(value, dtype=float)
    if array.shape != shape:
        raise ValueError(f"`{name}` must have shape {shape}, found {array.shape}")
    return array
