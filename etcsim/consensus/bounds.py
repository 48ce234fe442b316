"""Theoretical bounds of Chapter 2: ultimate bounds r1, r2, closed forms, inter-event bounds."""

from __future__ import annotations

import math

import numpy as np

from etcsim.consensus.design import h1_matrix
from etcsim.engine.topology import Topology

__all__ = [
    "hung_r2",
    "iet_lower_bound",
    "seyboth_r2",
    "tau1_corrected",
    "ultimate_bounds",
]


def _pieces(topology: Topology, P, c, B, R):
    n = P.shape[0]
    N = topology.n
    r = topology.left_eigenvector()
    W = np.kron(np.eye(N) - np.outer(np.ones(N), r), np.eye(n))
    P_inv = np.linalg.inv(P)
    RP = np.kron(R, P_inv)
    coupling = c * B @ B.T @ P_inv
    F1 = RP @ W @ np.kron(topology.adjacency, coupling)
    F2 = RP @ W @ np.kron(topology.laplacian(), coupling)
    eig_rp = np.linalg.eigvalsh(RP)
    return F1, F2, eig_rp.min(), eig_rp.max()


def ultimate_bounds(
    topology: Topology, A, B, P, tau, mu, lipschitz, c, floor, *, unit_r: bool = False
) -> dict[str, float]:
    """Ultimate bounds r1 (2.36) for ETC-A and r2 (2.62) for ETC-B.

    r_k = 2 ||F_k|| lambda_max(R ⊗ P^-1) / (lambda_min(H2) lambda_min(R ⊗ P^-1)) sqrt(N) c_l with
    F1 = (R ⊗ P^-1) W (Adj ⊗ c B B^T P^-1) (2.37), F2 the same with L (2.63), and
    H2 = -R ⊗ (P H1 P) (2.38). `unit_r` uses R = I (the author's script) instead of diag(r);
    the bounds do not depend on it. `floor` is c_l, or the vector of per-agent floors (the
    heterogeneous generalisation replaces sqrt(N) c_l by its norm).

    Also returns the "sqrt" variant of spec 02 §6.4 (for information) and lambda_min(H2).
    """
    N = topology.n
    R = np.eye(N) if unit_r else np.diag(topology.left_eigenvector())
    F1, F2, lo, hi = _pieces(topology, np.asarray(P, float), c, np.asarray(B, float), R)
    H1 = h1_matrix(
        np.asarray(A, float), np.asarray(B, float), np.asarray(P, float), tau, mu, lipschitz
    )
    H2 = -np.kron(R, P @ H1 @ P)
    lam_h2 = float(np.linalg.eigvalsh(0.5 * (H2 + H2.T)).min())
    size = (
        float(np.linalg.norm(np.broadcast_to(floor, (N,))))
        if np.ndim(floor)
        else math.sqrt(N) * floor
    )
    factor = 2.0 * hi / (lam_h2 * lo) * size
    n1, n2 = np.linalg.norm(F1, 2), np.linalg.norm(F2, 2)
    sqrt_factor = 2.0 * math.sqrt(hi / lo) / lam_h2 * size
    return {
        "r1": float(n1 * factor),
        "r2": float(n2 * factor),
        "r1_sqrt": float(n1 * sqrt_factor),
        "r2_sqrt": float(n2 * sqrt_factor),
        "lambda_min_H2": lam_h2,
        "norm_F1": float(n1),
        "norm_F2": float(n2),
    }


def seyboth_r2(topology: Topology, c0: float) -> float:
    """Closed form (2.65), Seyboth et al. 2013: r2 = ||L|| sqrt(N) c0 / lambda_2(L)."""
    lap = topology.laplacian()
    lam2 = np.sort(np.linalg.eigvalsh(0.5 * (lap + lap.T)))[1]
    return float(np.linalg.norm(lap, 2) * math.sqrt(topology.n) * c0 / lam2)


def hung_r2(topology: Topology, c: float, lipschitz: float, floor: float) -> float:
    """Closed form (2.67), Hung et al. 2019: r2 = c ||L|| sqrt(N) c_l / (c lambda_2(L_s) - l)."""
    lap = topology.laplacian()
    lam2 = np.sort(np.linalg.eigvalsh(0.5 * (lap + lap.T)))[1]
    return float(
        c * np.linalg.norm(lap, 2) * math.sqrt(topology.n) * floor / (c * lam2 - lipschitz)
    )


def tau1_corrected(topology, A, B, P, tau, mu, lipschitz, c, floor, ceiling, xi0_norm) -> float:
    """Zeno lower bound tau_1 (2.60), corrected per spec 02 errata E3 (labelled 'corrected').

    tau_1 = ln(1 + c_l kappa / u_bar) / kappa, kappa = ||A|| + l, with
    u_bar = ||G|| (beta(||xi0||, 0) + gamma(sqrt(N) c_u)) + ||T|| sqrt(N) c_u,
    G = c L ⊗ B B^T P^-1, T = c Adj ⊗ B B^T P^-1 (E3: the printed T lacks c, and u_bar already
    bounds ||B u|| so the printed extra ||B|| is dropped), beta(s, 0) = sqrt(lmax / lmin) s and
    gamma(s) the (2.55) gain with theta -> 1. Numerically vacuous (about 1e-9 s in §8.1).
    """
    N = topology.n
    R = np.diag(topology.left_eigenvector())
    B, P = np.asarray(B, float), np.asarray(P, float)
    F1, _, lo, hi = _pieces(topology, P, c, B, R)
    H1 = h1_matrix(np.asarray(A, float), B, P, tau, mu, lipschitz)
    lam_h2 = float(np.linalg.eigvalsh(-np.kron(R, P @ H1 @ P)).min())
    coupling = B @ B.T @ np.linalg.inv(P)
    G = np.kron(c * topology.laplacian(), coupling)
    T = np.kron(c * topology.adjacency, coupling)
    s_u = math.sqrt(N) * ceiling
    gamma = 2.0 * np.linalg.norm(F1, 2) * hi / (lam_h2 * lo) * s_u
    u_bar = (
        np.linalg.norm(G, 2) * (math.sqrt(hi / lo) * xi0_norm + gamma) + np.linalg.norm(T, 2) * s_u
    )
    kappa = float(np.linalg.norm(np.asarray(A, float), 2) + lipschitz)
    if kappa == 0:
        return float(floor / u_bar)
    return float(math.log1p(floor * kappa / u_bar) / kappa)


def iet_lower_bound(h_next: float, u_bar: float, kappa: float) -> float:
    """A-posteriori inter-event bound of spec 02 §6.5 for one interval.

    t_{k+1} - t_k >= ln(1 + kappa h(t_{k+1}) / u_bar) / kappa (h / u_bar when kappa = 0), where
    u_bar = sup ||B u_i|| over the interval. Infinite when u_bar = 0.
    """
    if u_bar <= 0:
        return math.inf
    if kappa == 0:
        return h_next / u_bar
    return math.log1p(kappa * h_next / u_bar) / kappa
