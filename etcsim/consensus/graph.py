"""Graph theory of spec 02 §1: left eigenvector and generalized algebraic connectivity (2.1)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import scipy.linalg

from etcsim.engine.topology import Topology

if TYPE_CHECKING:
    import networkx as nx

__all__ = ["algebraic_connectivity", "as_topology"]


def as_topology(graph: Topology | np.ndarray | nx.Graph) -> Topology:
    """A `Topology` from itself, an adjacency matrix (row = receiver) or a networkx graph.

    A networkx edge ``u -> v`` with attribute ``weight`` (default 1) means v receives from u;
    nodes are taken in sorted order.
    """
    if isinstance(graph, Topology):
        return graph
    if isinstance(graph, np.ndarray):
        return Topology(np.asarray(graph, dtype=float))
    import networkx as nx

    if isinstance(graph, nx.Graph):
        adj = nx.to_numpy_array(graph, nodelist=sorted(graph.nodes), weight="weight").T
        return Topology(adj)
    return Topology(np.asarray(graph, dtype=float))


def algebraic_connectivity(graph: Topology | np.ndarray | nx.Graph) -> float:
    """Generalized algebraic connectivity (2.1).

    a(L) = min over x != 0 with r^T x = 0 of x^T (R L + L^T R) x / (2 x^T R x), computed as the
    smallest generalized eigenvalue of (U^T (RL + L^T R) U / 2, U^T R U) on an orthonormal basis
    U of r-perp (spec 02 §1, implementation). Equals lambda_2(L_s) on balanced graphs.

    Raises
    ------
    ValueError
        If the graph is not strongly connected.
    """
    topology = as_topology(graph)
    r = topology.left_eigenvector()
    lap = topology.laplacian()
    R = np.diag(r)
    U = scipy.linalg.null_space(r[None, :])
    M = 0.5 * U.T @ (R @ lap + lap.T @ R) @ U
    S = U.T @ R @ U
    return float(scipy.linalg.eigh(M, S, eigvals_only=True).min())
