"""Spec 06 §8 and §10.1 D1-D5: the stability claims of Chapter 6 as checks on runs of the models.

D1 (Lemma 6.1, Type I): d/dt 1/2 ||e_p||^2 = -e_p^T K_p e_p exactly, so ||e_p|| decays between
e^(-0.4 t) and e^(-0.2 t). D2 (Theorem 6.1, sharp form): a constant position bias b leaves
||e|| -> ||b||. D3 (Lemma 6.2): continuous coordination on the directed 3-cycle decays at
exactly 1.5 k_c. D4 (Lemma 6.4): under coordination-ETC the disagreement ends below
c_G sqrt(2 N) h_inf = 0.163 rad. D5: each 3-D tracker alone, saturated, converges.
"""

import numpy as np
import pytest

from etcsim.analysis.metrics import scalar_matrix
from etcsim.runner import simulate as run
from tests.conftest import scenario

ORACLE = ["dec.controller.target=truth", "dec.controller.saturate=false"]


def _signal(result, name):
    return scalar_matrix(result.signals, name, result.topology.n)


def test_d1_type_i_error_decays_between_the_gain_bounds():
    """D1: 2-D tracker 1, Type I, the true target fed to the controller, no saturation."""
    result = run(
        scenario(
            "dec_2d_1",
            *ORACLE,
            "dec.controller.type=I",
            "horizon=40",
            "dec.report.tail=40",
            "dec.report.after=0",
            "dec.report.rate_after=0",
        )
    )
    t, e_p = _signal(result, "e_p")
    ratio = e_p[:, 0] / e_p[0, 0]
    assert np.all(ratio >= np.exp(-0.4 * t) * (1 - 1e-5))
    assert np.all(ratio <= np.exp(-0.2 * t) * (1 + 1e-5))
    # Not the trivial bound: the decay is strictly inside the band somewhere.
    assert ratio[-1] < 0.9 * np.exp(-0.2 * t[-1]) and ratio[-1] > 1.1 * np.exp(-0.4 * t[-1])
    _, e_gamma = _signal(result, "e_gamma")
    assert np.abs(e_gamma).max() == 0.0  # Type I: gamma' = omega_d exactly


def test_d2_a_position_bias_leaves_its_norm_as_the_pursuit_error():
    """D2: Type II with q-hat = q + b, b = (3, -2), v-hat = v: ||e|| -> ||b|| = 3.6056 within
    0.01 by 60 s, and ||e_p-hat|| < 1e-3 by 60 s."""
    result = run(
        scenario(
            "dec_2d_1",
            *ORACLE,
            "dec.controller.bias=[3.0, -2.0]",
            "horizon=80",
            "dec.report.tail=20",
            "dec.report.after=0",
            "dec.report.rate_after=0",
        )
    )
    t, e = _signal(result, "e")
    _, e_hat = _signal(result, "e_p_hat")
    late = t >= 60.0
    assert np.abs(e[late, 0] - np.hypot(3.0, 2.0)).max() < 0.01
    assert e_hat[late, 0].max() < 1e-3
    assert e[0, 0] > 10.0  # it started far off


def test_d3_continuous_coordination_decays_at_exactly_one_and_a_half_k_c():
    """D3: ||xi(t)|| = e^(-0.3 t) ||xi(0)|| to 0.5 % for t <= 30 s; the mean advances at
    bar-omega to 1e-6."""
    result = run(
        scenario(
            "dec_coordination_2d",
            "horizon=30",
            "dec.report.tail=10",
            "dec.report.after=0",
            "dec.report.rate_after=0",
        )
    )
    t, gamma = _signal(result, "gamma")
    xi = np.linalg.norm(gamma - gamma.mean(axis=1, keepdims=True), axis=1)
    np.testing.assert_allclose(xi / (np.exp(-0.3 * t) * xi[0]), 1.0, rtol=5e-3)
    drift = gamma.mean(axis=1) - gamma[0].mean() - 0.05 * t
    assert np.abs(drift).max() < 1e-6


def test_d4_coordination_etc_ends_within_the_lemma_bound():
    """D4: Type I coordination-ETC, h = 2 e^(-0.05 t) + 0.1, 20 random gamma(0) in [0, 2 pi)^3:
    max_ij |gamma_i - gamma_j| <= 0.163 rad for t >= 200 s (the spec's prototype: 0.100)."""
    rng = np.random.default_rng(2026)
    worst = []
    for gamma0 in rng.uniform(0.0, 2 * np.pi, size=(20, 3)):
        trackers = "[" + ", ".join(f"{{gamma: {float(g)!r}}}" for g in gamma0) + "]"
        result = run(
            scenario(
                "dec_coordination_2d",
                "dec.coordination.mode=etc",
                f"dec.trackers={trackers}",
                "dec.report.after=200",
            )
        )
        t, gamma = _signal(result, "gamma")
        spread = gamma.max(axis=1) - gamma.min(axis=1)
        worst.append(spread[t >= 200.0].max())
        assert result.summary["totals"]["violations"] == 0
        assert result.summary["metrics"]["coord_broadcasts"] >= 3  # the t = 0 broadcasts
    assert max(worst) <= 0.163
    assert max(worst) > 0.0


@pytest.mark.parametrize("tracker", [0, 1, 2])
def test_d5_each_3d_tracker_alone_converges(tracker):
    """D5: 3-D, Type II, the true target, saturation on: ||e|| < 0.01 by t = 50 s."""
    base = scenario("dec_3d_3")
    tr = base.params.trackers[tracker]
    phase = 2 * np.pi * tracker / 3
    init = (
        f"[{{p: {list(tr.p)}, attitude: {list(tr.attitude)}, gamma: {tr.gamma}, "
        f"x_hat: {list(tr.x_hat)}, P0: {list(tr.P0)}}}]"
    )
    result = run(
        scenario(
            "dec_3d_1",
            "dec.controller.target=truth",
            f"dec.trackers={init}",
            f"dec.curve.phases=[{phase}]",
            "horizon=60",
            "dec.report.tail=10",
            "dec.report.after=0",
            "dec.report.rate_after=0",
        )
    )
    t, e = _signal(result, "e")
    assert e[t >= 50.0, 0].max() < 0.01
    assert e[0, 0] > 1.0
