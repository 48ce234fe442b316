"""Spec 02 §9 items 1-4: graph utilities, reference gains, bounds, the Riccati designer."""

import math

import numpy as np
import pytest

from etcsim.consensus.bounds import (
    hung_r2,
    iet_lower_bound,
    seyboth_r2,
    tau1_corrected,
    ultimate_bounds,
)
from etcsim.consensus.design import (
    DesignSpec,
    InfeasibleDesign,
    lmi_margin,
    riccati_design,
    search,
    verify,
)
from etcsim.consensus.graph import algebraic_connectivity
from etcsim.consensus.model import AgentModel, ExpressionTerm, SineTerm
from etcsim.engine.topology import Topology
from etcsim.expressions import compile_expression

ADJ = np.array(
    [
        [0, 0, 0, 0, 0, 1],
        [1, 0, 0, 0, 0, 1],
        [0, 1, 0, 0, 1, 0],
        [0, 0, 1, 0, 0, 0],
        [0, 0, 1, 1, 0, 0],
        [0, 1, 0, 0, 1, 0],
    ],
    dtype=float,
)
A = np.array([[0, 1, 0, 0], [-2, -1, 2, 0], [0, 0, 0, 2], [1.95, 0, -1.95, 0]], dtype=float)
B = np.array([[0.0], [1.0], [0.0], [0.0]])
P = np.array(
    [
        [109.9174, -118.0489, 75.1311, -64.9442],
        [-118.0489, 514.5727, 40.7710, 37.4653],
        [75.1311, 40.7710, 113.9943, -37.1640],
        [-64.9442, 37.4653, -37.1640, 66.8825],
    ],
)
TAU, MU, L = 1125.7, 95.4558, 0.333
SIX = Topology(ADJ)


def test_six_agent_graph():
    """Item 1: balanced, strongly connected, r = 1/6, a(L) = 0.5."""
    assert SIX.is_balanced() and SIX.is_strongly_connected()
    np.testing.assert_allclose(SIX.left_eigenvector(), np.full(6, 1 / 6), atol=1e-12)
    assert algebraic_connectivity(SIX) == pytest.approx(0.5, abs=1e-12)


@pytest.mark.parametrize(
    ("topology", "expected"),
    [
        (Topology(np.array([[0, 1, 0], [0, 0, 1], [2, 1, 0]], dtype=float)), 1.381966),
        (Topology.from_edges([[1, 2], [2, 3], [3, 4]], directed=False), 2 - math.sqrt(2)),
        (Topology.from_edges([[1, 2], [2, 3], [3, 4], [4, 1]], directed=True), 1.0),
    ],
    ids=["unbalanced", "undirected-path", "directed-ring"],
)
def test_algebraic_connectivity(topology, expected):
    """Item 1 and spec 02 §1 checks."""
    assert algebraic_connectivity(topology) == pytest.approx(expected, abs=1e-6)


def test_not_strongly_connected_is_refused():
    with pytest.raises(ValueError, match="not strongly connected"):
        algebraic_connectivity(Topology.from_edges([[1, 2], [2, 3]], directed=True))


def test_reference_gains():
    """Item 2: K, c = tau / a(L) = 2251.4 and LMI lambda_max = -11.578 < 0."""
    d = verify(A, B, P, TAU, MU, L)
    np.testing.assert_allclose(d.K[0], [-0.04703, -0.01336, 0.02849, -0.02235], atol=5e-5)
    assert TAU / algebraic_connectivity(SIX) == pytest.approx(2251.4, abs=0.1)
    assert d.lmi_max_eig == pytest.approx(-11.578, abs=1e-3)


def test_ultimate_bounds_reference_values():
    """Item 3: r1 = 0.11021, r2 = 0.21392 (±1e-4), the same for R = I, linear in c0."""
    c = TAU / 0.5
    b = ultimate_bounds(SIX, A, B, P, TAU, MU, L, c, 1e-3)
    assert b["r1"] == pytest.approx(0.11021, abs=1e-4)
    assert b["r2"] == pytest.approx(0.21392, abs=1e-4)
    assert b["lambda_min_H2"] == pytest.approx(21.245, abs=1e-3)
    assert b["norm_F1"] == pytest.approx(2.6087, abs=1e-4)
    assert b["norm_F2"] == pytest.approx(5.0638, abs=1e-4)
    unit = ultimate_bounds(SIX, A, B, P, TAU, MU, L, c, 1e-3, unit_r=True)
    assert unit["r1"] == pytest.approx(b["r1"], rel=1e-9)
    assert unit["r2"] == pytest.approx(b["r2"], rel=1e-9)
    ten = ultimate_bounds(SIX, A, B, P, TAU, MU, L, c, 1e-2)
    assert ten["r1"] == pytest.approx(10 * b["r1"], rel=1e-12)
    assert b["r1_sqrt"] == pytest.approx(0.00814, abs=1e-5)


def test_seyboth_closed_form_equals_generic():
    """Item 3: (2.65) on a 4-path with c0 = 0.1 gives 1.1657, as the generic r2."""
    path = Topology.from_edges([[1, 2], [2, 3], [3, 4]], directed=False)
    lam2 = 2 - math.sqrt(2)
    generic = ultimate_bounds(
        path, np.zeros((1, 1)), np.ones((1, 1)), np.ones((1, 1)), lam2, 1.0, 0.0, 1.0, 0.1
    )["r2"]
    assert seyboth_r2(path, 0.1) == pytest.approx(1.1657, abs=1e-4)
    assert seyboth_r2(path, 0.1) == pytest.approx(generic, abs=1e-9)


def test_hung_closed_form_equals_generic():
    """Item 3: (2.67) on a directed 4-ring with l = 0.5, tau = 1, P = mu = 1 gives 0.8."""
    ring = Topology.from_edges([[1, 2], [2, 3], [3, 4], [4, 1]], directed=True)
    lam2 = algebraic_connectivity(ring)
    c = 1.0 / lam2
    generic = ultimate_bounds(
        ring, np.zeros((1, 1)), np.ones((1, 1)), np.ones((1, 1)), 1.0, 1.0, 0.5, c, 0.1
    )["r2"]
    assert hung_r2(ring, c, 0.5, 0.1) == pytest.approx(0.8, abs=1e-9)
    assert hung_r2(ring, c, 0.5, 0.1) == pytest.approx(generic, abs=1e-9)


def test_designer_returns_verified_design():
    """Item 4: (mu, tau, eps_Q) = (0.1, 20, 1) is feasible with lambda_max about -1.1e-3."""
    d = riccati_design(A, B, L, 20.0, 0.1, 1.0)
    assert d.lmi_max_eig == pytest.approx(-1.1e-3, rel=0.05)
    assert lmi_margin(A, B, d.P, d.tau, d.mu, L) < 0
    best = search(A, B, L, DesignSpec(), score=lambda design: design.tau)
    assert best.lmi_max_eig <= -1e-6
    assert best.tau == min(DesignSpec().tau_grid)


def test_designer_refuses_infeasible_systems():
    """Item 4: an unstable mode the input cannot reach makes every candidate infeasible."""
    A_bad = np.diag([1.0, -1.0])
    B_bad = np.array([[0.0], [1.0]])
    with pytest.raises(InfeasibleDesign, match="no feasible"):
        search(A_bad, B_bad, 0.0, DesignSpec(), score=lambda d: d.tau)
    with pytest.raises(InfeasibleDesign, match=r"LMI \(2\.31c\) violated"):
        verify(A, B, P, 1.0, MU, L)


def test_designer_uses_the_reduced_inequality_when_l_is_zero():
    """Item 4, Remark 2.2: for l = 0, H1 = AP + PA^T - 2 tau BB^T < 0 only."""
    d = riccati_design(np.zeros((1, 1)), np.ones((1, 1)), 0.0, 2.0, 1.0, 0.1)
    assert lmi_margin(np.zeros((1, 1)), np.ones((1, 1)), d.P, 2.0, 1.0, 0.0) == pytest.approx(
        -0.1 * d.P[0, 0] ** 2, rel=1e-9
    )


def test_tau1_is_positive_and_vacuous():
    """§6.2 (iii): tau_1 (corrected) is about 2.7e-9 s for §8.1: positive, tiny."""
    xi0 = 14.2966
    tau1 = tau1_corrected(SIX, A, B, P, TAU, MU, L, TAU / 0.5, 1e-3, 5.001, xi0)
    assert 0 < tau1 < 1e-6
    assert tau1 == pytest.approx(2.7e-9, rel=0.05)


def test_iet_lower_bound_limits():
    """§6.5: ln(1 + kappa h / u) / kappa, tending to h / u as kappa -> 0."""
    assert iet_lower_bound(0.5, 2.0, 0.0) == 0.25
    assert iet_lower_bound(0.5, 2.0, 1e-9) == pytest.approx(0.25, rel=1e-8)
    assert iet_lower_bound(0.5, 2.0, 4.0) == pytest.approx(math.log(2.0) / 4.0)


def test_sine_term_and_expression_language_agree():
    """The §2.7 library term equals the same expression written in the scenario language."""
    sine = AgentModel.from_spec(A, B, SineTerm(out_component=4, in_component=3, gain=-0.333), L)
    expr = AgentModel.from_spec(
        A, B, ExpressionTerm(components=("0", "0", "0", "-0.333*sin(x3)")), L
    )
    x = np.array([[0.1, 2.0], [0.3, -1.0], [1.2, 0.4], [0.0, 5.0]])
    np.testing.assert_allclose(sine.f(x, 0.0), expr.f(x, 0.0), rtol=1e-15)
    assert sine.kappa == pytest.approx(4.35414, abs=1e-5)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("__import__('os')", "unknown function"),
        ("x9", "unknown name 'x9'; expected one of x1"),
        ("x1 +", "expected an arithmetic expression"),
        ("x1.real", "unsupported construct"),
    ],
)
def test_expression_language_is_safe(text, match):
    with pytest.raises(ValueError, match=match):
        compile_expression(text, ["x1", "x2", "x3", "x4"])


def test_expression_backends_agree():
    """The same text compiled for numpy and for CasADi gives the same numbers."""
    import casadi as ca

    text = "50*cos(gamma) + tanh(gamma)**2 - abs(gamma)/sqrt(2)"
    num = compile_expression(text, ["gamma"])
    sym = ca.SX.sym("g")
    fn = ca.Function("f", [sym], [compile_expression(text, ["gamma"], backend="casadi")(sym)])
    for g in (-1.3, 0.0, 0.7):
        assert float(fn(g)) == pytest.approx(float(num(g)), rel=1e-14)


def test_nominal_flow_compensates_a_constant_drift():
    """Delay compensation (§4.7) on x' = v_d: Phi(t1; t0, x0) = x0 + v_d (t1 - t0)."""
    from etcsim.consensus.model import ConstantDrift

    model = AgentModel.from_spec(
        np.zeros((1, 1)), np.ones((1, 1)), ConstantDrift(value=(1.5,)), 0.0
    )
    assert model.flow(np.array([2.0]), 1.0, 1.2)[0] == pytest.approx(2.3, abs=1e-12)


def test_graph_inputs_agree():
    """a(L) from a Topology, an adjacency matrix and a weighted networkx DiGraph."""
    import networkx as nx

    from etcsim.consensus.graph import as_topology

    adj = np.array([[0, 1, 0], [0, 0, 1], [2, 1, 0]], dtype=float)
    g = nx.DiGraph()
    for i in range(3):
        for j in range(3):
            if adj[i, j]:
                g.add_edge(j, i, weight=adj[i, j])  # j -> i: i receives from j
    np.testing.assert_array_equal(as_topology(g).adjacency, adj)
    assert algebraic_connectivity(g) == pytest.approx(algebraic_connectivity(adj), abs=1e-12)
