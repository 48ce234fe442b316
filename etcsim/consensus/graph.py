"""Graph theory of spec 02 §1: left eigenvector and generalized algebraic connectivity (2.1)."""

from __future__ import annotations

import numpy as np
import scipy.linalg

from etcsim.engine.topology import Topology

__all__ = ["algebraic_connectivity"]


def algebraic_connectivity(topology: Topology) -> float:
    """Generalized algebraic connectivity (2.1).

    a(L) = min over x != 0 with r^T x = 0 of x^T (R L + L^T R) x / (2 x^T R x), computed as the
    smallest generalized eigenvalue of (U^T (RL + L^T R) U / 2, U^T R U) on an orthonormal basis
    U of r-perp (spec 02 §1, implementation). Equals lambda_2(L_s) on balanced graphs.

    Raises
    ------
    ValueError
        If the graph is not strongly connected.
    """
    r = topology.left_eigenvector()
    lap = topology.laplacian()
    R = np.diag(r)
    U = scipy.linalg.null_space(r[None, :])
    M = 0.5 * U.T @ (R @ lap + lap.T @ R) @ U
    S = U.T @ R @ U
    return float(scipy.linalg.eigh(M, S, eigvals_only=True).min())
