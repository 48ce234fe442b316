"""The MPC path follower (spec 03 §4): the sampled-data OCP (3.42) in CasADi, solved by IPOPT.

Transcription (spec 03 §4.5): multiple shooting over N_p = T_p / delta intervals with
piecewise-constant controls (v_gamma, r), fixed-step RK4 (`etcsim.ocp.rk4`) with `substeps` per
interval for the dynamics (3.40) and the stage cost l = x'Qx + u_a'R u_a (integrated as an extra
state), simple bounds (3.41) on the controls, and the contractive constraint (3.42h) built from
the auxiliary Lyapunov law (3.45). The solver is built once per vehicle in `build` and reused,
warm started from the previous optimum; it is never pickled (design §7).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from functools import partial
from typing import Literal

import casadi as ca
import numpy as np

from etcsim.config import config, param
from etcsim.cpf.model import error_dynamics, lyapunov, lyapunov_rate, lyapunov_rate_under_law
from etcsim.cpf.paths import Path
from etcsim.interrupts import call_interruptibly
from etcsim.ocp import ipopt_succeeded, rk4

__all__ = ["PathFollowerSolution", "PathFollowerMpcSpec", "PathFollowerMpc"]


@config
class PathFollowerMpcSpec:
    """Section ``cpf.mpc``: the OCP (3.42) and its transcription."""

    horizon: float = param(2.0, doc="prediction horizon T_p, in s", gt=0.0)
    Q: tuple[float, float, float] = param((1.0, 1.0, 2.0), doc="state weight diag(Q)")
    R: tuple[float, float] = param((2.0, 20.0), doc="input-deviation weight diag(R)")
    v_gamma_max: float = param(0.05, doc="bound v_max on |v_gamma| (3.41)", gt=0.0)
    vc_prediction: Literal["predict", "hold"] = param(
        "predict", doc="predict v_c over the horizon (3.42c-f) or hold its current value"
    )
    contractive: Literal["instantaneous", "finite_difference", "none"] = param(
        "instantaneous", doc="contractive constraint: exact (3.42h), a finite difference, or none"
    )
    substeps: int = param(4, doc="RK4 substeps per control interval", ge=1)
    max_iter: int = param(200, doc="IPOPT iteration limit", ge=1)


@dataclass(frozen=True)
class PathFollowerSolution:
    """First control of the optimum, or of the fallback law when IPOPT failed."""

    v_gamma: float
    r: float
    success: bool
    solve_ms: float
    contractive_residual: float


class PathFollowerMpc:
    """OCP (3.42) for one vehicle; `build` once, then `solve` at every tick.

    Parameters
    ----------
    path : Path
        The vehicle's path.
    tick : float
        Sampling interval delta, in s.
    spec : PathFollowerMpcSpec
        Weights, horizon, options.
    r_max : float
        Turn-rate bound, rad/s.
    gains : tuple of float
        (k1, k2, k3) of the auxiliary law (3.45).
    speed : DesiredSpeed
        Desired speed v_d(gamma) and its time-like variable z.
    k_c, tanh_gain : float
        Coordination gain and tanh gain mu of (3.26), for the predicted v_c.
    weights : sequence of float
        In-weights a_ij of the vehicle's neighbours, in the order estimates are passed.
    """

    def __init__(
        self,
        path: Path,
        tick,
        spec: PathFollowerMpcSpec,
        r_max,
        gains,
        speed,
        k_c,
        tanh_gain,
        weights,
    ) -> None:
        self.path, self.tick, self.spec = path, tick, spec
        self.r_max, self.gains, self.speed = r_max, gains, speed
        self.k_c, self.mu, self.weights = k_c, tanh_gain, list(weights)
        self.n_steps = max(1, round(spec.horizon / tick))
        self._solver = None
        self._warm = None

    def _predicted_vc(self, gamma, tau, vc0, z_estimates):
        if self.spec.vc_prediction == "hold" or not self.weights:
            return vc0
        # Along the nominal flow an estimate's z grows at exactly 1 per second (3.42e,f).
        z_i = self.speed.z_symbolic(gamma)
        s = sum(
            a * (z_i - (z_est + tau)) for a, z_est in zip(self.weights, z_estimates, strict=True)
        )
        return -self.k_c * ca.tanh(self.mu * s)

    def _rates(self, tau, state, control, vc0, estimates):
        """(3.40) and the stage cost l at tau into the horizon: the OCP's f(tau, y)."""
        ex, ey, epsi, gamma = state[0], state[1], state[2], state[3]
        v_gamma, r = control[0], control[1]
        _, _, g, kappa, _ = self.path.geometry(gamma)
        speed_ref = self.speed.symbolic(gamma) + self._predicted_vc(gamma, tau, vc0, estimates)
        dex, dey, depsi = error_dynamics(ex, ey, epsi, v_gamma, r, g, kappa, g * speed_ref)
        q, rw = self.spec.Q, self.spec.R
        ua0 = -v_gamma + speed_ref * ca.cos(epsi)
        ua1 = r - kappa * g * v_gamma
        cost = q[0] * ex**2 + q[1] * ey**2 + q[2] * epsi**2 + rw[0] * ua0**2 + rw[1] * ua1**2
        return ca.vertcat(dex, dey, depsi, v_gamma, cost)

    def build(self) -> PathFollowerMpc:
        """Transcribe the OCP and create the IPOPT solver (once)."""
        n = self.n_steps
        X = ca.SX.sym("X", 4, n + 1)
        U = ca.SX.sym("U", 2, n)
        x0 = ca.SX.sym("x0", 4)
        vc0 = ca.SX.sym("vc0")
        est = ca.SX.sym("est", len(self.weights))
        estimates = [est[k] for k in range(len(self.weights))]
        k1, k2, k3 = self.gains
        cost, g_cons, lbg, ubg = 0, [X[:, 0] - x0], [0.0] * 4, [0.0] * 4
        for k in range(n):
            rates = partial(self._rates, control=U[:, k], vc0=vc0, estimates=estimates)
            y = rk4(rates, k * self.tick, ca.vertcat(X[:, k], 0), self.tick, self.spec.substeps)
            cost += y[4]
            g_cons.append(X[:, k + 1] - y[:4])
            lbg += [0.0] * 4
            ubg += [0.0] * 4
        residual = self._contractive_expression(x0, U[:, 0], X[:, 1], vc0, k1, k2, k3)
        if residual is not None:
            g_cons.append(residual)
            lbg.append(-ca.inf)
            ubg.append(0.0)
        w = ca.vertcat(ca.reshape(U, -1, 1), ca.reshape(X, -1, 1))
        p = ca.vertcat(x0, vc0, est)
        nlp = {"x": w, "f": cost, "g": ca.vertcat(*g_cons), "p": p}
        # Warm-start settings: the previous optimum is near the new one, so start close to the
        # central path (small mu_init) and push the warm start only slightly off the bounds.
        opts = {
            "ipopt.print_level": 0,
            "print_time": False,
            "ipopt.sb": "yes",
            "ipopt.max_iter": self.spec.max_iter,
            "ipopt.warm_start_init_point": "yes",
            "ipopt.mu_init": 1e-4,
            "ipopt.mu_strategy": "adaptive",
            "ipopt.warm_start_bound_push": 1e-6,
            "ipopt.warm_start_mult_bound_push": 1e-6,
        }
        self._solver = ca.nlpsol("mpc", "ipopt", nlp, opts)
        residual_out = residual if residual is not None else ca.SX(0)
        self._residual = ca.Function("residual", [U[:, 0], X[:, 1], p], [residual_out])
        self._lbg, self._ubg = np.array(lbg), np.array(ubg)
        vmax, rmax = self.spec.v_gamma_max, self.r_max
        self._lbw = np.concatenate([np.tile([-vmax, -rmax], n), np.full(4 * (n + 1), -np.inf)])
        self._ubw = np.concatenate([np.tile([vmax, rmax], n), np.full(4 * (n + 1), np.inf)])
        return self

    def _contractive_expression(self, x0, u0, x1, vc0, k1, k2, k3):
        ex, ey, epsi, gamma = x0[0], x0[1], x0[2], x0[3]
        _, _, g, kappa, _ = self.path.geometry(gamma)
        speed = g * (self.speed.symbolic(gamma) + vc0)
        target = lyapunov_rate_under_law(ex, ey, epsi, k1, k2, k3)
        if self.spec.contractive == "instantaneous":
            return lyapunov_rate(ex, ey, epsi, u0[0], u0[1], g, kappa, speed, k3) - target
        if self.spec.contractive == "finite_difference":
            v1 = lyapunov(x1[0], x1[1], x1[2], k3)
            return (v1 - lyapunov(ex, ey, epsi, k3)) / self.tick - target
        return None

    def solve(self, state, vc0: float, z_estimates, fallback) -> PathFollowerSolution:
        """First optimal control from state (e_x, e_y, e_psi, gamma); `fallback` = u_n(x).

        `z_estimates` are the time-like variables z(gammahat_ij) of the neighbour estimates.

        On an IPOPT failure the fallback law is returned with ``success=False`` (spec 03 §4.5).
        Controls are clipped to U_pf: IPOPT relaxes simple bounds by about 1e-8.
        """
        p = np.concatenate([state, [vc0], z_estimates])
        n = self.n_steps
        if self._warm is None:
            w0 = np.concatenate([np.tile(fallback, n), np.tile(state, n + 1)])
            args = {"x0": w0}
        else:
            args = dict(self._warm)
        start = time.perf_counter()
        # IPOPT would swallow a Ctrl-C as a failed solve: raise it instead (etcsim.interrupts).
        sol = call_interruptibly(
            self._solver, p=p, lbx=self._lbw, ubx=self._ubw, lbg=self._lbg, ubg=self._ubg, **args
        )
        ms = 1e3 * (time.perf_counter() - start)
        ok = ipopt_succeeded(self._solver.stats())
        w = np.asarray(sol["x"]).ravel()
        if not ok:
            self._warm = None
            v_gamma, r = fallback
        else:
            self._warm = {"x0": w, "lam_x0": sol["lam_x"], "lam_g0": sol["lam_g"]}
            v_gamma, r = w[0], w[1]
        v_gamma = float(np.clip(v_gamma, -self.spec.v_gamma_max, self.spec.v_gamma_max))
        r = float(np.clip(r, -self.r_max, self.r_max))
        x1 = w[2 * n + 4 : 2 * n + 8]
        residual = float(self._residual([v_gamma, r], x1, p))
        return PathFollowerSolution(v_gamma, r, ok, ms, residual)
