"""The CPF fast paths and closed forms agree with the plain formulas of spec 03 over random states.

What runs in place of a formula: the numba right-hand side of the coordination model
(`etcsim.cpf.compiled.coordination`), the vehicle's exact LTI segments in w = u (cos psi, sin psi)
(`VehicleCore.lti_block`), its vectorised output signals (`VehicleCore.columns`), the mapped path
geometry (`Path.sample`) and the closed-form Lyapunov rate of the contractive constraint
(`lyapunov_rate`). Tolerance: 1e-12 of the largest value compared.
"""

import math

import casadi as ca
import numpy as np
import pytest
import scipy.linalg

from etcsim.cpf.agent import CoordinationAgent, EtcSettings
from etcsim.cpf.coordination import DesiredSpeed
from etcsim.cpf.mechanism import CommSpec
from etcsim.cpf.model import error_dynamics, lyapunov, lyapunov_rate, unicycle_step
from etcsim.cpf.paths import CirclePaths, LinePaths, ParametricPaths, build_paths
from etcsim.cpf.vehicle import CORE, VehicleCore, core_index
from etcsim.engine.settings import MonitoringSpec
from etcsim.triggers import ConstantThreshold

FAMILIES = {
    "line": LinePaths(a=50.0, c=(0.0, 0.1), d=(-10.0, 5.0)),
    "circle": CirclePaths(a=(30.0, 42.0)),
    "parametric": ParametricPaths(x=("40*cos(gamma) + 3*gamma",), y=("25*sin(2*gamma)",)),
}


def assert_close(fast, plain) -> None:
    plain = np.asarray(plain, dtype=float)
    np.testing.assert_allclose(fast, plain, rtol=0, atol=1e-12 * max(1.0, np.abs(plain).max()))


@pytest.mark.parametrize("neighbours", [[], [0], [0, 2, 3]], ids=["alone", "one", "three"])
def test_compiled_coordination_is_3_19_with_3_26(rng, neighbours):
    """`coordination` (numba) and `CoordinationAgent.derivative` equal gamma' = c + v_c with
    v_c = -k_c tanh(mu sum_j a_ij (gamma / c - gammahat_ij / c)), every estimate at c."""
    c, k_c, mu = 0.02, 0.008, 1.3
    weights = rng.uniform(0.5, 2.0, len(neighbours))
    etc = EtcSettings(
        comm=CommSpec(),
        speed=DesiredSpeed(c, None, 0.0, (0.0, 1.0)),
        threshold=ConstantThreshold(value=0.01),
        monitoring=MonitoringSpec(),
    )
    agent = CoordinationAgent(1, rng.uniform(0, 1, 4), neighbours, weights, k_c=k_c, mu=mu, etc=etc)
    compiled = agent.compiled()
    for _ in range(200):
        z = rng.uniform(-1.0, 3.0, agent.z0.size)
        s = sum(a * (z[0] / c - z[2 + k] / c) for k, a in enumerate(weights))
        plain = np.full(z.size, c)
        plain[0] = c - k_c * math.tanh(mu * s)
        dz = np.full_like(z, np.nan)
        compiled.rhs(0.0, z, compiled.params, dz)
        assert_close(dz, plain)
        assert_close(agent.derivative(0.0, z), plain)


def random_core(rng, core: VehicleCore) -> np.ndarray:
    """A core state whose w is u (cos psi, sin psi), as every tick leaves it."""
    zc = np.zeros(len(CORE))
    for name, (lo, hi) in {
        "x": (-30, 30),
        "y": (-30, 30),
        "psi": (-30, 30),
        "gamma": (-0.5, 2.0),
        "u": (0.2, 2.0),
        "r": (-0.2, 0.2),
        "v_gamma": (-0.05, 0.05),
        "v_c": (-0.008, 0.008),
    }.items():
        zc[core_index(name)] = rng.uniform(lo, hi)
    u, psi = zc[core_index("u")], zc[core_index("psi")]
    zc[core_index("wx")], zc[core_index("wy")] = u * math.cos(psi), u * math.sin(psi)
    return zc


def vehicle_core(path) -> VehicleCore:
    return VehicleCore(0, path, None, {}, (0.3, 0.06, 0.09), {})


def test_lti_block_is_the_unicycle_under_held_inputs(rng):
    """M z + b equals (3.2) with u, r, v_gamma, v_c held: x' = u cos psi, y' = u sin psi,
    w' = r u (-sin psi, cos psi), psi' = r, gamma' = v_gamma; and its exact flow over h is the
    closed-form ZOH step `unicycle_step` (spec 03 §1.1)."""
    core = vehicle_core(build_paths(FAMILIES["line"])[0])
    i = {name: core_index(name) for name in CORE}
    for _ in range(200):
        zc = random_core(rng, core)
        u, r, psi = zc[i["u"]], zc[i["r"]], zc[i["psi"]]
        plain = np.zeros(len(CORE))
        plain[[i["x"], i["y"]]] = u * math.cos(psi), u * math.sin(psi)
        plain[[i["wx"], i["wy"]]] = -r * u * math.sin(psi), r * u * math.cos(psi)
        plain[i["psi"]], plain[i["gamma"]] = r, zc[i["v_gamma"]]
        M, b = core.lti_block(zc)
        assert_close(M @ zc + b, plain)
        h = float(rng.uniform(0.01, 5.0))
        aug = np.zeros((len(CORE) + 1, len(CORE) + 1))
        aug[:-1, :-1], aug[:-1, -1] = M, b
        flowed = (scipy.linalg.expm(aug * h) @ np.append(zc, 1.0))[:-1]
        x, y, psi_h = unicycle_step(zc[i["x"]], zc[i["y"]], psi, u, r, h)
        assert_close(flowed[[i["x"], i["y"], i["psi"]]], [x, y, psi_h])


@pytest.mark.parametrize("family", FAMILIES)
def test_output_signals_are_the_pointwise_path_error(rng, family):
    """`columns` on a (10, k) block equals (3.4) and V (3.47) sample by sample; its e_psi,
    the angle of exp(i (psi - psi_P)), is `wrap_angle`'s remainder."""
    core = vehicle_core(build_paths(FAMILIES[family])[0])
    block = np.column_stack([random_core(rng, core) for _ in range(60)])
    columns = core.columns(np.arange(60.0), block)
    plain = np.array([core.error(block[:, k]) for k in range(60)])
    assert_close(columns["ex"], plain[:, 0])
    assert_close(columns["ey"], plain[:, 1])
    assert_close(columns["epsi"], plain[:, 2])
    assert_close(columns["V"], [lyapunov(*row, 0.09) for row in plain])


@pytest.mark.parametrize("family", FAMILIES)
def test_mapped_geometry_is_the_pointwise_geometry(rng, family):
    """`Path.sample` (the geometry mapped over an array) equals `Path.at` gamma by gamma."""
    for path in build_paths(FAMILIES[family]):
        gammas = rng.uniform(-1.0, 3.0, 40)
        plain = np.array([path.at(g) for g in gammas]).T
        assert_close(path.sample(gammas), plain)


@pytest.mark.parametrize("family", ["line", "circle"])
def test_closed_form_lyapunov_rate_is_the_gradient_along_3_14(rng, family):
    """`lyapunov_rate` (spec 03 §4.4, the kappa e_x e_y terms cancelled by hand) equals
    grad V . f(x, u) with f the error dynamics (3.14) and the gradient taken by CasADi."""
    e = ca.SX.sym("e", 3)
    vg, r, g, kappa, u, k3 = (ca.SX.sym(name) for name in ("vg", "r", "g", "kappa", "u", "k3"))
    rates = ca.vertcat(*error_dynamics(e[0], e[1], e[2], vg, r, g, kappa, u))
    gradient = ca.jacobian(lyapunov(e[0], e[1], e[2], k3), e)
    rate = ca.Function("rate", [e, vg, r, g, kappa, u, k3], [gradient @ rates])
    path = build_paths(FAMILIES[family])[0]
    for _ in range(200):
        ex, ey = rng.normal(0.0, 20.0, 2)
        epsi = rng.uniform(-math.pi, math.pi)
        args = (rng.uniform(-0.05, 0.05), rng.uniform(-0.2, 0.2))
        _, _, g_, kappa_, _ = path.at(rng.uniform(0.0, 1.0))
        speed = g_ * rng.uniform(0.012, 0.028)
        plain = float(rate([ex, ey, epsi], *args, g_, kappa_, speed, 0.09))
        fast = lyapunov_rate(ex, ey, epsi, *args, g_, kappa_, speed, 0.09)
        assert fast == pytest.approx(plain, rel=1e-12, abs=1e-14)
