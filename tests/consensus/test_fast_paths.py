"""The consensus fast paths agree with the plain formulas of spec 02 over random states.

What runs: the numba right-hand side `etcsim.consensus.compiled.sine_network` (the §2.7 sine
term), the exact LTI segments of an affine f (`ConsensusAgent.lti`, `ConsensusNetwork.lti`)
and the stacked numpy `derivative` (checked bitwise against the per-copy one, with the scalar
trigger, in tests/engine/test_speed_paths.py). Each is compared here with Algorithm 2.1 written
out copy by copy:

    x_i' = A x_i + f(x_i) + B u_i,   xhat_i' = A xhat_i + f(xhat_i),
    xhat_ij' = A xhat_ij + f(xhat_ij)

with u_i = c K sum_j a_ij (s_i - xhat_ij), s_i = x_i (ETC-A, periodic) or xhat_i (ETC-B), or the
held sample under ZOH. Tolerance: 1e-12 of the largest rate (the fast paths sum in another order).
"""

import numpy as np
import pytest

from etcsim.consensus.agent import ConsensusAgent, ConsensusNetwork
from etcsim.consensus.model import AgentModel, ConstantDrift, SineTerm, ZeroTerm
from etcsim.engine.settings import MonitoringSpec
from etcsim.triggers import ConstantThreshold

SENDERS = [0, 2, 3]
WEIGHTS = [1.0, 0.5, 2.0]


def random_model(rng, n: int, m: int, term) -> AgentModel:
    return AgentModel.from_spec(rng.normal(size=(n, n)), rng.normal(size=(n, m)), term, 1.0)


def make_agent(rng, model: AgentModel, law: str, zoh: bool) -> ConsensusAgent:
    monitoring = MonitoringSpec(mode="sampled", Ts=0.01, zoh_control=True) if zoh else None
    return ConsensusAgent(
        1,
        rng.normal(size=(4, model.n)),
        SENDERS,
        WEIGHTS,
        model,
        rng.normal(size=(model.m, model.n)),
        law,
        threshold=ConstantThreshold(value=0.2),
        period=0.1,
        monitoring=monitoring,
    )


def plain_derivative(agent: ConsensusAgent, t: float, z: np.ndarray) -> np.ndarray:
    """Algorithm 2.1 copy by copy (module docstring)."""
    model, n = agent.model, agent.n
    x, replica = z[:n], z[n : 2 * n]
    own = replica if agent.law == "etc_b" else x
    if agent.zoh:
        u = z[agent._u]
    else:
        u = sum(
            a * agent.gain @ (own - agent.estimate(z, j))
            for j, a in zip(agent.senders, agent.weights, strict=True)
        )
    dz = np.zeros_like(z)
    dz[:n] = model.A @ x + model.f(x, t) + model.B @ u
    dz[n : 2 * n] = model.A @ replica + model.f(replica, t)
    for j in agent.senders:
        e = agent.estimate(z, j)
        dz[agent._slot[j]] = model.A @ e + model.f(e, t)
    return dz


def assert_rates_agree(fast: np.ndarray, plain: np.ndarray) -> None:
    np.testing.assert_allclose(fast, plain, rtol=0, atol=1e-12 * max(1.0, np.abs(plain).max()))


LAWS = [("etc_a", False), ("etc_b", False), ("periodic", False), ("etc_a", True)]
LAW_IDS = ["etc_a", "etc_b", "periodic", "etc_a_zoh"]
SHAPES = [(2, 1, 1, 1), (3, 2, 3, 2)]


@pytest.mark.parametrize(("law", "zoh"), LAWS, ids=LAW_IDS)
@pytest.mark.parametrize(("n", "m", "out", "into"), SHAPES, ids=["2x1", "3x2"])
def test_compiled_sine_network_is_the_plain_formula(rng, law, zoh, n, m, out, into):
    """`sine_network` (numba) equals Algorithm 2.1 with f_out = gain sin(x_in), before and
    after a change of in-weights (which rebuilds the packed law)."""
    model = random_model(rng, n, m, SineTerm(out_component=out, in_component=into, gain=0.7))
    agent = make_agent(rng, model, law, zoh)
    for weights in (WEIGHTS, [0.3, 0.0, 1.7]):
        agent.set_weights(weights)
        compiled = agent.compiled()
        for _ in range(50):
            z = rng.normal(size=agent.z0.shape) * rng.uniform(0.1, 10.0)
            t = float(rng.uniform(0.0, 20.0))
            dz = np.full_like(z, np.nan)
            compiled.rhs(t, z, compiled.params, dz)
            assert_rates_agree(dz, plain_derivative(agent, t, z))
            assert_rates_agree(agent.derivative(t, z), plain_derivative(agent, t, z))


@pytest.mark.parametrize(("law", "zoh"), LAWS, ids=LAW_IDS)
@pytest.mark.parametrize("drift", [None, (0.3, -1.2)], ids=["zero", "drift"])
def test_lti_segment_is_the_plain_formula(rng, law, zoh, drift):
    """For an affine f the exact segment dz/dt = M z + b (`lti`) equals Algorithm 2.1."""
    term = ZeroTerm() if drift is None else ConstantDrift(value=drift)
    model = random_model(rng, 2, 1, term)
    agent = make_agent(rng, model, law, zoh)
    lti = agent.lti()
    for _ in range(50):
        z = rng.normal(size=agent.z0.shape) * rng.uniform(0.1, 10.0)
        assert_rates_agree(lti.matrix @ z + lti.offset, plain_derivative(agent, 0.0, z))


@pytest.mark.parametrize("drift", [None, (0.3, -1.2, 0.5)], ids=["zero", "drift"])
def test_network_lti_is_protocol_2_3(rng, drift):
    """Continuous communication: (I kron A) x + d + (L kron B c K) x equals, agent by agent,
    x_i' = A x_i + d + B c K sum_j a_ij (x_i - x_j)."""
    term = ZeroTerm() if drift is None else ConstantDrift(value=drift)
    model = random_model(rng, 3, 2, term)
    gain = rng.normal(size=(2, 3))
    adjacency = rng.uniform(0.0, 2.0, (5, 5)) * (rng.random((5, 5)) < 0.6)
    np.fill_diagonal(adjacency, 0.0)
    network = ConsensusNetwork(rng.normal(size=(5, 3)), adjacency, model, gain)
    lti = network.lti()
    for _ in range(50):
        x = rng.normal(size=(5, 3)) * rng.uniform(0.1, 10.0)
        plain = np.stack(
            [
                model.A @ x[i]
                + model.f(x[i], 0.0)
                + model.B @ gain @ sum(adjacency[i, j] * (x[i] - x[j]) for j in range(5))
                for i in range(5)
            ]
        ).ravel()
        assert_rates_agree(lti.matrix @ x.ravel() + lti.offset, plain)
        assert_rates_agree(network.derivative(0.0, x.ravel()), plain)
