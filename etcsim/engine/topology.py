"""Communication topology: weighted digraphs from an adjacency matrix, an edge list or networkx.

Convention (spec 02 §1): ``adjacency[i, j] > 0`` iff agent ``i`` receives from agent ``j``, so
row ``i`` lists the senders agent ``i`` listens to. Agent ids in scenario files are 1-based;
every array here is 0-based.
"""

from __future__ import annotations

import inspect
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from etcsim.config import config, param

__all__ = ["GraphSpec", "Topology", "TopologyEvent"]


@config
class GraphSpec:
    """The graph: exactly one of ``adjacency``, ``edges`` or ``generator``.

    ``edges`` entries are ``[src, dst]`` or ``[src, dst, weight]`` with 1-based ids; with
    ``directed: false`` every edge carries messages both ways. ``generator`` names a networkx
    graph generator called with ``params``.
    """

    adjacency: tuple[tuple[float, ...], ...] | None = param(
        None, doc="adjacency matrix, row i = receiver i, entry j = weight of sender j"
    )
    edges: tuple[tuple[float, ...], ...] | None = param(
        None, doc="edge list [[src, dst], ...] or [[src, dst, weight], ...], 1-based ids"
    )
    nodes: int | None = param(
        None, doc="number of agents for an edge list (default: largest id)", ge=1
    )
    generator: str | None = param(None, doc="networkx generator name, e.g. cycle_graph")
    params: dict | None = param(None, doc="keyword arguments of the networkx generator")
    directed: bool = param(False, doc="edges and generated graphs are directed")

    def check(self) -> list[tuple[str, str]]:
        """Cross-field checks: exactly one graph source, well-formed entries."""
        given = [k for k in ("adjacency", "edges", "generator") if getattr(self, k) is not None]
        if len(given) != 1:
            return [("", f"expected exactly one of adjacency, edges, generator; found {given}")]
        errors = []
        if self.adjacency is not None:
            n = len(self.adjacency)
            if n == 0:
                return [("adjacency", "expected at least one row, found none")]
            for i, row in enumerate(self.adjacency):
                if len(row) != n:
                    errors.append((f"adjacency.{i}", f"expected {n} entries, found {len(row)}"))
                elif any(w < 0 for w in row):
                    errors.append((f"adjacency.{i}", "expected non-negative weights"))
                elif row[i] != 0:
                    errors.append((f"adjacency.{i}.{i}", "expected 0 (no self-loops)"))
        if self.edges is not None:
            if not self.edges and self.nodes is None:
                return [("edges", "expected at least one edge (or nodes: N), found none")]
            n = self.nodes or max((int(e[k]) for e in self.edges for k in (0, 1)), default=0)
            for k, e in enumerate(self.edges):
                if len(e) not in (2, 3):
                    errors.append((f"edges.{k}", f"expected [src, dst(, weight)], found {list(e)}"))
                elif not all(float(v).is_integer() and 1 <= v <= n for v in e[:2]) or e[0] == e[1]:
                    errors.append(
                        (f"edges.{k}", f"expected two distinct ids in 1..{n}, found {list(e[:2])}")
                    )
                elif len(e) == 3 and e[2] <= 0:
                    errors.append((f"edges.{k}.2", f"expected a positive weight, found {e[2]}"))
        if self.generator is not None:
            errors += _generator_check(self.generator, self.params or {}, self.directed)
        return errors


# Keyword arguments that Topology.from_networkx supplies itself, where the generator has them.
_SUPPLIED = ("seed", "create_using", "directed")
# networkx's dispatch machinery adds these to every generator; they choose a backend.
_DISPATCH = ("backend", "backend_kwargs")


def _is_generator(fn: object) -> bool:
    """A function of ``networkx.generators``: one that builds a graph from parameters."""
    module = getattr(fn, "__module__", None) or ""
    return callable(fn) and not inspect.isclass(fn) and module.startswith("networkx.generators.")


def _generator_check(name: str, params: dict, directed: bool) -> list[tuple[str, str]]:
    """The generator exists, `params` are its keyword arguments, and it builds a graph.

    The trial build uses a fixed seed: a random generator's feasibility (``n * d`` even for
    ``random_regular_graph``) does not depend on it.
    """
    import networkx as nx

    fn = getattr(nx, name, None)
    if not _is_generator(fn):
        what = "a networkx graph generator (from networkx.generators)"
        return [("generator", f"expected {what}, found {name!r}")]
    accepted = {
        p.name: p
        for p in inspect.signature(fn).parameters.values()
        if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY) and p.name not in _DISPATCH
    }
    for key in params:
        if key not in accepted:
            allowed = ", ".join(accepted)
            return [(f"params.{key}", f"unknown parameter of {name}; expected one of: {allowed}")]
    for key, p in accepted.items():
        if p.default is p.empty and key not in params and key not in _SUPPLIED:
            return [(f"params.{key}", f"missing; {name} needs it")]
    try:
        topology = Topology.from_networkx(
            name, params, directed=directed, seed=np.random.SeedSequence(0)
        )
    # A third-party function called with user values: what it raises for a bad value is bad
    # input, reported in one line.
    except (nx.NetworkXException, TypeError, ValueError, ArithmeticError, LookupError) as exc:
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        return [("params", f"expected parameters that {name} accepts, found: {reason}")]
    if topology.n == 0:
        return [("params", f"expected a graph with at least one node, found none from {name}")]
    return []


@config
class TopologyEvent:
    """A scheduled topology change: from time ``t`` on, the graph is ``graph``."""

    t: float = param(doc="instant of the change, in s", ge=0.0)
    graph: GraphSpec = param(doc="the graph from then on (same number of agents)")


@dataclass(frozen=True)
class Topology:
    """A weighted digraph held as its adjacency matrix (row = receiver).

    Parameters
    ----------
    adjacency : ndarray, shape (N, N)
        ``adjacency[i, j]`` is the weight with which agent i hears agent j.
    """

    adjacency: np.ndarray

    @classmethod
    def from_spec(cls, spec: GraphSpec, seed: np.random.SeedSequence | None = None) -> Topology:
        """Build from a validated `GraphSpec`; `seed` feeds random networkx generators."""
        if spec.adjacency is not None:
            return cls(np.array(spec.adjacency, dtype=float))
        if spec.edges is not None:
            return cls.from_edges(spec.edges, spec.nodes, directed=spec.directed)
        return cls.from_networkx(
            spec.generator, spec.params or {}, directed=spec.directed, seed=seed
        )

    @classmethod
    def from_edges(
        cls, edges: Sequence[Sequence[float]], nodes: int | None = None, *, directed: bool
    ) -> Topology:
        """From ``[src, dst(, weight)]`` rows with 1-based ids."""
        n = nodes or max(int(max(e[0], e[1])) for e in edges)
        adj = np.zeros((n, n))
        for e in edges:
            src, dst, w = int(e[0]) - 1, int(e[1]) - 1, float(e[2]) if len(e) == 3 else 1.0
            adj[dst, src] = w
            if not directed:
                adj[src, dst] = w
        return cls(adj)

    @classmethod
    def from_networkx(
        cls, name: str, params: dict, *, directed: bool, seed: np.random.SeedSequence | None = None
    ) -> Topology:
        """From a networkx generator; an edge ``u -> v`` means v receives from u."""
        import networkx as nx

        fn = getattr(nx, name)
        kwargs = dict(params)
        accepts = inspect.signature(fn).parameters
        if "seed" in accepts and "seed" not in kwargs and seed is not None:
            kwargs["seed"] = int(seed.generate_state(1)[0])
        if "create_using" in accepts and "create_using" not in kwargs and directed:
            kwargs["create_using"] = nx.DiGraph
        elif "directed" in accepts and "directed" not in kwargs:
            kwargs["directed"] = directed
        built = fn(**kwargs)
        if not isinstance(built, nx.Graph):
            raise TypeError(f"{name} returns {type(built).__name__}, not a graph")
        graph = nx.convert_node_labels_to_integers(built, ordering="sorted")
        if not directed:
            graph = graph.to_undirected()
        adj = nx.to_numpy_array(graph, nodelist=sorted(graph.nodes), weight="weight").T
        np.fill_diagonal(adj, 0.0)
        return cls(adj)

    @property
    def n(self) -> int:
        """Number of agents N."""
        return self.adjacency.shape[0]

    def in_neighbours(self, i: int) -> np.ndarray:
        """Agents that `i` receives from (0-based), sorted."""
        return np.flatnonzero(self.adjacency[i] > 0)

    def out_neighbours(self, i: int) -> np.ndarray:
        """Agents that receive `i`'s broadcasts (0-based), sorted."""
        return np.flatnonzero(self.adjacency[:, i] > 0)

    def laplacian(self) -> np.ndarray:
        """L = D_in - Adj (spec 02 §1); L 1 = 0."""
        return np.diag(self.adjacency.sum(axis=1)) - self.adjacency

    def is_strongly_connected(self) -> bool:
        """A directed path joins every ordered pair of agents (one strong component)."""
        from scipy.sparse import csr_array
        from scipy.sparse.csgraph import connected_components

        count, _ = connected_components(
            csr_array(self.adjacency > 0), directed=True, connection="strong"
        )
        return count == 1

    def is_balanced(self, tol: float = 1e-12) -> bool:
        """In-degree equals out-degree at every node (1^T L = 0)."""
        return bool(np.allclose(self.adjacency.sum(axis=1), self.adjacency.sum(axis=0), atol=tol))

    def left_eigenvector(self) -> np.ndarray:
        """Lemma 2.1: r > 0 with r^T L = 0 and sum(r) = 1, for a strongly connected graph.

        Up to 64 agents, the null space of ``L^T`` by an SVD (cheap there, and bit for
        bit the vector, hence the gains c = tau / a(L), of earlier releases). Above, one sparse
        linear solve: with r_0 = 1, the other entries solve the reduced system
        ``L[1:, 1:]^T r_1: = -L[0, 1:]^T``, which is non-singular for a strongly connected graph
        (a principal minor of an irreducible singular M-matrix). A result that is not finite,
        not positive or leaves a residual goes to the SVD too, which names why the graph does
        not qualify.
        """
        svd_max = 64
        r = self._left_eigenvector_solve() if self.n > svd_max else None
        if r is not None:
            return r
        null = scipy.linalg.null_space(self.laplacian().T)
        if null.shape[1] != 1:
            raise ValueError(f"graph is not strongly connected: dim null(L^T) = {null.shape[1]}")
        r = null[:, 0] / null[:, 0].sum()
        if np.any(r <= 0):
            raise ValueError("graph is not strongly connected: left eigenvector has r_i <= 0")
        return r

    def _left_eigenvector_solve(self) -> np.ndarray | None:
        """The fast path of `left_eigenvector`, or None where it cannot vouch for its result."""
        import warnings

        import scipy.sparse
        import scipy.sparse.linalg

        n = self.n
        if n == 1:
            return np.ones(1)
        lap_t = scipy.sparse.csc_matrix(self.laplacian().T)
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore")
            try:
                rest = scipy.sparse.linalg.spsolve(lap_t[1:, 1:], -lap_t[1:, 0].toarray()[:, 0])
            except RuntimeError:  # an exactly singular factor
                return None
        r = np.concatenate(([1.0], np.atleast_1d(rest)))
        if not np.isfinite(r).all() or np.any(r <= 0.0):
            return None
        r /= r.sum()
        scale = np.abs(lap_t).sum(axis=1).max() * np.abs(r).max()
        if np.abs(lap_t @ r).max() > 1e-10 * scale:
            return None
        return r

    def undirected_pairs(self) -> list[tuple[int, int]]:
        """Unordered pairs {i, j}, i < j, joined by an edge in either direction."""
        a = (self.adjacency > 0) | (self.adjacency.T > 0)
        return [(i, j) for i in range(self.n) for j in range(i + 1, self.n) if a[i, j]]
