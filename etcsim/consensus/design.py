"""Gain design, Algorithm 2.2: find (P, tau, mu) satisfying LMI (2.31c), then K = -B^T P^-1.

No SDP solver is among the dependencies, so the design follows spec 02 §5.2: with Q = P^-1 and
a margin eps_Q > 0, the indefinite-weight Riccati equation

    A^T Q + Q A - Q (2 tau B B^T - mu l I) Q + (l / mu + eps_Q) I = 0

gives exactly H1 = -eps_Q P^2 < 0 (2.39). A grid over (mu, tau, eps_Q) is searched and the
feasible designs ranked by the user's objective. Every design, searched or supplied (reference
mode), is verified against the block LMI (2.31c) itself.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Literal

import numpy as np
import scipy.linalg

from etcsim.config import config, param
from etcsim.errors import EtcsimError

__all__ = [
    "Design",
    "DesignSpec",
    "InfeasibleDesign",
    "h1_matrix",
    "lmi_margin",
    "riccati_design",
]


class InfeasibleDesign(EtcsimError, ValueError):
    """No (P, tau, mu) satisfies LMI (2.31c), or a supplied one violates it."""


@config
class DesignSpec:
    """Section ``consensus.gains``: reference (P, tau, mu) or a Riccati search (spec 02 §5)."""

    mode: Literal["reference", "design"] = param(
        "design", doc="verify a supplied (P, tau, mu), or search with the Riccati route"
    )
    P: tuple[tuple[float, ...], ...] | None = param(None, doc="reference P = P^T > 0")
    tau: float | None = param(None, doc="reference tau > 0", gt=0.0)
    mu: float | None = param(None, doc="reference mu > 0 (unused when l = 0)", gt=0.0)
    c: float | None = param(None, doc="coupling gain c >= tau / a(L); default tau / a(L)", gt=0.0)
    objective: Literal["min_c", "min_r1", "min_r1_c_max"] = param(
        "min_c", doc="ranking of searched designs: smallest c, smallest r1, or r1 with c <= c_max"
    )
    c_max: float | None = param(None, doc="largest admissible c for min_r1_c_max", gt=0.0)
    mu_grid: tuple[float, ...] = param(
        tuple(float(v) for v in np.logspace(-3, 3, 13).round(6)), doc="candidate mu values"
    )
    tau_grid: tuple[float, ...] = param(
        tuple(float(v) for v in np.logspace(-1, 4, 16).round(6)), doc="candidate tau values"
    )
    eps_q_grid: tuple[float, ...] = param((1e-3, 1e-2, 1e-1, 1.0), doc="candidate eps_Q margins")
    min_margin: float = param(
        1e-6, doc="searched designs need lambda_max of (2.31c) <= -min_margin", ge=0.0
    )

    def check(self) -> list[tuple[str, str]]:
        """Reference mode needs P and tau; min_r1_c_max needs c_max."""
        if self.mode == "reference" and (self.P is None or self.tau is None):
            return [("P", "expected P and tau in reference mode")]
        if self.objective == "min_r1_c_max" and self.c_max is None:
            return [("c_max", "expected c_max with objective min_r1_c_max")]
        return []


@dataclass(frozen=True)
class Design:
    """A verified design: P, tau, mu, K = -B^T P^-1 and the LMI margin (its lambda_max < 0)."""

    P: np.ndarray
    tau: float
    mu: float
    K: np.ndarray
    lmi_max_eig: float


def h1_matrix(A, B, P, tau, mu, lipschitz) -> np.ndarray:
    """H1 (2.39) = AP + PA^T - 2 tau BB^T + mu l I + (l / mu) P^2; without the l terms if l = 0."""
    n = A.shape[0]
    h1 = A @ P + P @ A.T - 2.0 * tau * B @ B.T
    if lipschitz > 0:
        h1 = h1 + mu * lipschitz * np.eye(n) + (lipschitz / mu) * P @ P
    return 0.5 * (h1 + h1.T)


def lmi_margin(A, B, P, tau, mu, lipschitz) -> float:
    """lambda_max of the block LMI (2.31c), or of H1 when l = 0 (Remark 2.2); < 0 is feasible."""
    n = A.shape[0]
    if lipschitz == 0:
        return float(np.linalg.eigvalsh(h1_matrix(A, B, P, tau, mu, 0.0)).max())
    top = A @ P + P @ A.T - 2.0 * tau * B @ B.T + mu * lipschitz * np.eye(n)
    block = np.block([[top, P], [P, -(mu / lipschitz) * np.eye(n)]])
    return float(np.linalg.eigvalsh(0.5 * (block + block.T)).max())


def verify(A, B, P, tau, mu, lipschitz) -> Design:
    """Check P = P^T > 0 and LMI (2.31c); return the design with K = -B^T P^-1.

    Raises
    ------
    InfeasibleDesign
        Naming which condition fails and by how much.
    """
    P = np.asarray(P, dtype=float)
    if not np.allclose(P, P.T, atol=1e-9 * np.abs(P).max()):
        raise InfeasibleDesign("gain design: P is not symmetric")
    eig_p = np.linalg.eigvalsh(P)
    if eig_p.min() <= 0:
        raise InfeasibleDesign(
            f"gain design: P is not positive definite (min eig {eig_p.min():.3g})"
        )
    margin = lmi_margin(A, B, P, tau, mu, lipschitz)
    if margin >= 0:
        raise InfeasibleDesign(
            f"gain design: LMI (2.31c) violated, lambda_max = {margin:.4g} >= 0 "
            f"(tau={tau:.6g}, mu={mu:.6g}, l={lipschitz:.6g})"
        )
    K = -B.T @ np.linalg.inv(P)
    return Design(P, float(tau), float(mu), K, margin)


def riccati_design(A, B, lipschitz, tau, mu, eps_q) -> Design:
    """One candidate of spec 02 §5.2 for fixed (mu, tau, eps_Q), verified.

    Raises
    ------
    InfeasibleDesign
        If the Riccati equation has no stabilising solution with Q > 0, or the LMI fails.
    """
    n, m = B.shape
    try:
        if lipschitz == 0:
            Q = scipy.linalg.solve_continuous_are(A, B, eps_q * np.eye(n), np.eye(m) / (2 * tau))
        else:
            Q = scipy.linalg.solve_continuous_are(
                A,
                np.hstack([B, np.eye(n)]),
                (lipschitz / mu + eps_q) * np.eye(n),
                scipy.linalg.block_diag(np.eye(m) / (2 * tau), -np.eye(n) / (mu * lipschitz)),
            )
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise InfeasibleDesign(f"gain design: Riccati equation unsolvable ({exc})") from None
    Q = 0.5 * (Q + Q.T)
    if not np.all(np.isfinite(Q)) or np.linalg.eigvalsh(Q).min() <= 0:
        raise InfeasibleDesign("gain design: Riccati solution Q is not positive definite")
    return verify(A, B, np.linalg.inv(Q), tau, mu, lipschitz)


def search(A, B, lipschitz, spec: DesignSpec, score) -> Design:
    """Every feasible grid design, ranked by `score(design)` (smaller is better; None = reject).

    Raises
    ------
    InfeasibleDesign
        If no grid point is feasible.
    """
    best, best_score = None, np.inf
    mus = spec.mu_grid if lipschitz > 0 else (1.0,)
    for mu, tau, eps_q in itertools.product(mus, spec.tau_grid, spec.eps_q_grid):
        try:
            design = riccati_design(A, B, lipschitz, tau, mu, eps_q)
        except InfeasibleDesign:
            continue
        if design.lmi_max_eig > -spec.min_margin:
            continue
        s = score(design)
        if s is not None and s < best_score:
            best, best_score = design, s
    if best is None:
        raise InfeasibleDesign(
            f"gain design: no feasible (P, tau, mu) on the {len(mus)}x{len(spec.tau_grid)}x"
            f"{len(spec.eps_q_grid)} grid (is (A, B) stabilizable? is l too large?)"
        )
    return best
